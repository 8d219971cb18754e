"""The registry finds every family module, and every family has its own test module."""

from __future__ import annotations

from pathlib import Path

import pytest

from coach_rig_ros.families import EffectError, families, family, make_effect
from coach_rig_ros.families.base import Family


def test_every_family_has_its_test_module() -> None:
    here = Path(__file__).parent
    missing = [f.name for f in families() if not (here / f"test_{f.name}.py").exists()]
    assert missing == []


def test_families_are_ordered_and_unique() -> None:
    names = [f.name for f in families()]
    assert len(set(names)) == len(names) and names[0] == "damping"
    assert [f.order for f in families()] == sorted(f.order for f in families())
    assert all(isinstance(f, Family) for f in families())
    with pytest.raises(EffectError, match="unknown effect family 'gearbox'; families: damping"):
        family("gearbox")


def test_every_diagnosable_family_nests_or_says_why_not() -> None:
    """A family's extensions are nested (nominal parameters given) or documented as not
    (damping: module docstring); ranges are inside the effect's own parameter limits."""
    from coach_rig_ros.families.base import ExtensionContext

    ctx = ExtensionContext(cb_modes=60, joint_regions=("rear_overhang",),
                           sensor_locations=("ACDOV",))
    for fam in families():
        exts = fam.extensions(ctx)
        assert bool(exts) == fam.diagnosable, fam.name
        for ext in exts:
            assert ext.family == fam.name
            mid = {f.name: (f.low * f.high) ** 0.5 if f.scale == "log" else 0.5 * (f.low + f.high)
                   for f in ext.factors}
            eff = ext.effect(mid)      # validated by the family: inside its limits
            assert eff == make_effect(fam.name, **dict(eff.params))
            if ext.nominal is None:
                assert fam.name == "damping", ext.name
