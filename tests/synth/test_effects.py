"""Each hidden-effect family changes the channels it should, and only those.

One proving-ground run of the nominal coach and one per family with its default parameters
(small mesh, 8 s from the rough class-D section, no sensor noise); band energies of the Welch
PSD in the analyzer's bands (0-3, 3-8, 8-12, 12-20, 20-45 Hz), ratio truth/nominal per
channel and band. Documented thresholds:

* expected channels: in at least one band the ratio leaves [1/1.5, 1.5] (a factor
  ``CHANGED`` = 1.5), in the direction given;
* unrelated channels (or channel bands, ``CH@lo-hi``): within [1/1.2, 1.2] (``UNCHANGED`` =
  1.2); for ``sensor`` every channel except the rotated triad is bit-identical.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from coach_rig_ros.signals.bands import DEFAULT_BANDS, band_energies
from coach_rig_ros.signals.psd import PSDConfig, welch_psd
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.synth.effects import FAMILIES, make_effect
from coach_rig_ros.synth.truth import TruthModel
from coach_rig_ros.vehicle.vpg import ProvingGround, VPGConfig, load_default_track

SPEC = ModelSpec(element_length=1.0, cb_modes=60)
CFG = VPGConfig(start_s=60.0, settle_s=1.0)
CHANGED = 1.5
UNCHANGED = 1.2

# family -> (expected channels with the direction of the strongest change: "+" more energy,
# "-" less, "+-" either), unrelated channels)
EXPECT: dict[str, tuple[dict[str, str], tuple[str, ...]]] = {
    "damping": ({"TCX09_BAK": "-", "ACFOHY": "-", "ACFOHX": "-", "ACBNVY": "-"},
                ("FDAHZ", "FFAHZ", "DDAHFZ", "DDAHBZ")),
    "modes": ({"TCX09_BAK": "+", "ACBOVY": "+", "TCX03_HB": "+"},
              ("FFAVZ", "FDAVZ", "FFAHX", "FDAHZ")),
    "joint": ({"TCX03_HB": "-", "ACDNHX": "-", "ACBOVX": "-"},
              ("FDAHZ", "FFAHX", "DDAVBZ", "FFAHZ")),
    "mounts": ({"ACBNVZ": "+", "ACFNHY": "-", "ACBOVY": "-"},
               ("FFAHX", "DDAVFZ", "DDAVBZ", "FDAVX")),
    # the dampers act on the sprung-mass modes everywhere; above the wheel hop the body's
    # vertical accelerations barely see them
    "damper": ({"DDAHBZ": "+", "DFAVZ": "+", "FFAVX": "+"},
               ("ACFNHZ@20-45", "ACDNVZ@20-45", "ACBOVZ@20-45", "FDAHZ@3-8")),
    "payload": ({"ACDNHY": "-", "TCX04_VF": "+", "FDAVY": "+"},
                ("DDAHFZ", "FFAVZ", "FFAHZ", "DDAHBZ")),
    "tyre_long": ({"FFAHX": "-", "FDAVX": "-", "FDAHX": "+-"},
                  ("FDAHZ", "FDAVZ", "FFAHZ")),
    "sensor": ({"ACDOVZ": "-", "ACDOVY": "-"}, ()),
}
"""Per family: expected channels with the direction of their strongest band change, and
unrelated channels (``CH``: every band; ``CH@lo-hi``: that band only)."""


def _unrelated(entry: str) -> tuple[str, list[int]]:
    ch, _, band = entry.partition("@")
    if not band:
        return ch, list(range(len(DEFAULT_BANDS)))
    lo, hi = (float(x) for x in band.split("-"))
    return ch, [DEFAULT_BANDS.index((lo, hi))]


@cache
def _run(effect: str | None) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    effs = (make_effect(effect),) if effect else ()
    tm = TruthModel(SPEC, effs)
    res = ProvingGround(tm.simulator("road"), load_default_track(), tyres=tm.tyres(),
                        config=CFG).run(8.0)
    h = res.history
    e = band_energies(welch_psd(h.data, h.sample_rate, PSDConfig(segment_s=2.0)),
                      DEFAULT_BANDS)
    return h.names, e, h.data


def test_every_family_has_a_test() -> None:
    assert set(EXPECT) == {f.name for f in FAMILIES}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(EXPECT))
def test_effect_changes_expected_channels_only(name: str) -> None:
    names, e0, y0 = _run(None)
    _, e1, y1 = _run(name)
    ratio = e1 / e0
    expected, unrelated = EXPECT[name]
    for ch, direction in expected.items():
        r = ratio[:, names.index(ch)]
        strongest = r[np.argmax(np.abs(np.log(r)))]
        assert max(strongest, 1.0 / strongest) >= CHANGED, (name, ch, r)
        if direction == "+":
            assert strongest > 1.0, (name, ch, r)
        elif direction == "-":
            assert strongest < 1.0, (name, ch, r)
    for entry in unrelated:
        ch, bands = _unrelated(entry)
        r = ratio[bands, names.index(ch)]
        assert np.all((r <= UNCHANGED) & (r >= 1.0 / UNCHANGED)), (name, entry, r)
    if name == "sensor":
        loc = str(make_effect("sensor")["location"])
        others = [i for i, n in enumerate(names) if not n.startswith(loc)]
        np.testing.assert_array_equal(y1[:, others], y0[:, others])
        # rotation about x keeps the x channel
        ix = names.index(loc + "X")
        np.testing.assert_allclose(y1[:, ix], y0[:, ix], rtol=1e-12, atol=1e-15)


@pytest.mark.slow
def test_a_rotated_sensor_applied_after_the_run_is_the_same_reading() -> None:
    """``rotate_triads`` on the nominal history == the rotation inside the run (the shortcut
    the diagnosis takes for output-only effects); a displaced sensor is not output-only."""
    from coach_rig_ros.synth.truth import TruthError, output_only, rotate_triads
    from coach_rig_ros.timehistory import TimeHistory

    names, _, y0 = _run(None)
    _, _, y1 = _run("sensor")
    eff = make_effect("sensor")
    assert output_only(eff) and not output_only(make_effect("sensor", dx=0.1))
    h0 = TimeHistory(names, ("g",) * len(names), 100.0, y0)
    after = rotate_triads(h0, [eff])
    np.testing.assert_allclose(after.data, y1, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(h0.data, y0)          # the cached run is not modified
    with pytest.raises(TruthError, match="changes the run"):
        rotate_triads(h0, [make_effect("sensor", dz=0.05)])
    with pytest.raises(TruthError, match=r"ACXXX"):
        rotate_triads(h0, [make_effect("sensor", location="ACXXX")])
