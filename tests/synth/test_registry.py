"""Effect registry: parsing, validation, the --list-effects text, model extensions."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from coach_rig_ros.families import (
    EffectError,
    effect_from_dict,
    families,
    list_effects_text,
    make_effect,
    parse_effect,
)
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.synth.cli import register
from coach_rig_ros.synth.truth import TruthError, apply_effects, truth_tyres, truth_vehicle

SPEC = ModelSpec(element_length=1.0, cb_modes=60)


def test_parse_fills_defaults_and_round_trips() -> None:
    e = parse_effect("joint:region=rear_overhang,scale=0.6")
    assert e["region"] == "rear_overhang" and e["scale"] == 0.6
    assert parse_effect(e.text()) == e
    assert effect_from_dict(e.as_dict()) == e
    d = parse_effect("damping")
    assert d["r1"] == 0.034 and d["above"] == 1.0


@pytest.mark.parametrize(("text", "match"), [
    ("nonsense", "unknown effect family 'nonsense'"),
    ("joint:stiffness=2", "unknown parameter 'stiffness'"),
    ("joint:region=roof_rack", "region = 'roof_rack' not allowed"),
    ("mounts:scale=-1", "scale must be >= 0.001"),
    ("mounts:scale=soft", "scale must be a number"),
    ("damper:rebound", "expected PARAM=VALUE"),
])
def test_bad_effects_are_named(text: str, match: str) -> None:
    with pytest.raises(EffectError, match=match):
        parse_effect(text)


def test_list_effects_documents_every_family_and_parameter() -> None:
    text = list_effects_text()
    for f in families():
        assert f"{f.name}  [{f.level}]" in text
        for p in f.params:
            assert p.name in text and f"[{p.unit}]" in text


def test_cli_register_help_and_list(capsys: pytest.CaptureFixture[str]) -> None:
    p = argparse.ArgumentParser(prog="coach-rig")
    register(p.add_subparsers(dest="verb"))
    with pytest.raises(SystemExit):
        p.parse_args(["synthesize", "--help"])
    assert "--list-effects" in capsys.readouterr().out
    a = p.parse_args(["synthesize", "--list-effects"])
    assert a.func(a) == 0
    assert "tyre_long" in capsys.readouterr().out
    a = p.parse_args(["synthesize", "--effect", "mounts:scale=0.7", "--effect", "damping",
                      "--cb-modes", "60"])
    assert a.effect == ["mounts:scale=0.7", "damping"]
    from coach_rig_ros.synth.synthesize import SynthError

    with pytest.raises(SynthError, match="--out"):
        a.func(a)


def test_vehicle_and_tyre_effects_change_the_config() -> None:
    base = truth_vehicle(SPEC, ())
    v = truth_vehicle(SPEC, (make_effect("mounts", scale=0.5, mount="PT_mount_FL"),
                             make_effect("damper", rebound=0.5, compression=2.0, axle="rear")))
    m0 = {m.name: m.stiffness for m in base.powertrain.mounts}
    for m in v.powertrain.mounts:
        f = 0.5 if m.name == "PT_mount_FL" else 1.0
        assert m.stiffness == tuple(f * k for k in m0[m.name])
    assert v.front.damper == base.front.damper
    for vel, f, f0 in zip(v.rear.damper.velocity, v.rear.damper.force, base.rear.damper.force,
                          strict=True):
        assert math.isclose(f, (0.5 if vel > 0 else 2.0) * f0)
    t = truth_tyres((make_effect("tyre_long", stiffness_scale=0.5, relaxation_scale=2.0),))
    t0 = truth_tyres(())
    for k in t.tyres:
        assert t.get(k).longitudinal_stiffness == 0.5 * t0.get(k).longitudinal_stiffness
        assert t.get(k).relaxation_long == 2.0 * t0.get(k).relaxation_long


def test_apply_effects_builds_extended_simulators() -> None:
    with pytest.raises(TruthError, match="tyre_long"):
        apply_effects(SPEC, ["tyre_long"], mode="rig")
    sim = apply_effects(SPEC, ["payload:mass_kg=1000,x=8.0", "damping:r1=0.05"], mode="rig")
    nom = apply_effects(SPEC, (), mode="rig")
    assert math.isclose(sim.static.total_mass - nom.static.total_mass, 1000.0, rel_tol=1e-6)
    zeta = sim.assembly.zeta[sim.assembly.body.n_rigid:]
    f = np.asarray(sim.assembly.body.frequencies_hz)[sim.assembly.body.n_rigid:]
    assert np.allclose(zeta[f < 10.0], 0.05)
    # rear payload moves load to the rear axle
    assert sim.static.axle_loads[1] - nom.static.axle_loads[1] > 1000.0


def test_misplaced_accelerometer_reads_alpha_cross_d() -> None:
    """A vertical offset d = (0, 0, dz) adds α × d = (α_y dz, -α_x dz, 0): x and y change, z
    does not; without rotation or offset the reading is the nominal one."""
    rng = np.random.default_rng(0)
    nom = apply_effects(SPEC, (), mode="rig")
    mis = apply_effects(SPEC, ["sensor:location=ACBOV,rx=0,dz=0.5"], mode="rig")
    u = 1e-3 * np.cumsum(rng.standard_normal((256, len(nom.assembly.input_names))), axis=0) / 16
    y0 = nom.step_block(u)
    y1 = mis.step_block(u)
    names = nom.sensors.names
    ix, iy, iz = (names.index(f"ACBOV{a}") for a in "XYZ")
    np.testing.assert_allclose(y1[:, iz], y0[:, iz], rtol=1e-12, atol=1e-15)
    assert np.max(np.abs(y1[:, ix] - y0[:, ix])) > 1e-4
    assert np.max(np.abs(y1[:, iy] - y0[:, iy])) > 1e-4
    others = [i for i in range(len(names)) if i not in (ix, iy, iz)]
    np.testing.assert_array_equal(y1[:, others], y0[:, others])
    # α from the body's rotation modes at the point, independently
    body = mis.assembly.body
    ip = body.point_index("ACBOV")
    mis.reset()
    raw = mis.step_raw(u)
    alpha = raw.zdd[:, :body.n_modes] @ body.point_modes[ip, 3:6, :].T
    np.testing.assert_allclose(y1[:, ix] - y0[:, ix], alpha[:, 1] * 0.5 / 9.81, rtol=1e-9,
                               atol=1e-12)
