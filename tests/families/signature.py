"""Shared oracle of the family tests: an effect changes the channels it should, and only those.

One proving-ground run of the nominal coach and one per effect (small mesh, 8 s from the rough
class-D section, no sensor noise); band energies of the Welch PSD in the analyzer's bands
(0-3, 3-8, 8-12, 12-20, 20-45 Hz), ratio truth/nominal per channel and band. Documented
thresholds:

* expected channels: in at least one band the ratio leaves [1/1.5, 1.5] (a factor
  ``CHANGED`` = 1.5), in the direction given (``+`` more energy, ``-`` less, ``+-`` either);
* unrelated channels (or channel bands, ``CH@lo-hi``): within [1/1.2, 1.2] (``UNCHANGED`` =
  1.2).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cache

import numpy as np

from coach_rig_ros.families import make_effect
from coach_rig_ros.signals.bands import DEFAULT_BANDS, band_energies
from coach_rig_ros.signals.psd import PSDConfig, welch_psd
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.synth.truth import TruthModel
from coach_rig_ros.vehicle.vpg import ProvingGround, VPGConfig, load_default_track

SPEC = ModelSpec(element_length=1.0, cb_modes=60)
CFG = VPGConfig(start_s=60.0, settle_s=1.0)
CHANGED = 1.5
UNCHANGED = 1.2


def _unrelated(entry: str) -> tuple[str, list[int]]:
    ch, _, band = entry.partition("@")
    if not band:
        return ch, list(range(len(DEFAULT_BANDS)))
    lo, hi = (float(x) for x in band.split("-"))
    return ch, [DEFAULT_BANDS.index((lo, hi))]


@cache
def run(effect: str | None) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Channel names, band energies ``(bands, channels)`` and the data of the run with the
    effect of family ``effect`` at its defaults (None: nominal)."""
    effs = (make_effect(effect),) if effect else ()
    tm = TruthModel(SPEC, effs)
    res = ProvingGround(tm.simulator("road"), load_default_track(), tyres=tm.tyres(),
                        config=CFG).run(8.0)
    h = res.history
    e = band_energies(welch_psd(h.data, h.sample_rate, PSDConfig(segment_s=2.0)),
                      DEFAULT_BANDS)
    return h.names, e, h.data


def assert_signature(name: str, expected: Mapping[str, str], unrelated: Sequence[str]) -> None:
    """The default effect of family ``name`` changes ``expected`` (channel -> direction of
    its strongest band change) and leaves ``unrelated`` alone (module docstring)."""
    names, e0, _ = run(None)
    _, e1, _ = run(name)
    ratio = e1 / e0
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
