"""Acceptance 2 of the modal evidence: the modes identified from two proving-ground runs of
the same coach over two realisations of the road (same track layout and obstacles, another
random profile) agree within their uncertainties -- the invariance band energies lack."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coach_rig_ros.conditions import TestConditions as Conditions
from coach_rig_ros.modal.measured import BagModes, bag_modes
from coach_rig_ros.modal.shapes import mac
from coach_rig_ros.signals.bands import band_energies
from coach_rig_ros.signals.psd import welch_psd
from coach_rig_ros.simulation import ModelSpec, build_simulator
from coach_rig_ros.vehicle.road import build_track, load_tracks
from coach_rig_ros.vehicle.vpg import ProvingGround

T95_5DOF = 2.571  # Student t, 97.5 % quantile, 5 degrees of freedom (6 segments)


@pytest.fixture(scope="module")
def two_roads() -> list[tuple[BagModes, object]]:
    out = []
    for seed in (2012, 77):
        sim = build_simulator(ModelSpec(), mode="road")
        cfg = dataclasses.replace(load_tracks().get(None), seed=seed)
        th = ProvingGround(sim, build_track(cfg), 40.0).run(60.0).history
        out.append((bag_modes(th, conditions=Conditions(track="proving_ground",
                                                         speed_kmh=40.0)), th))
    return out


@pytest.mark.slow
def test_modes_agree_over_two_road_realisations_band_energies_do_not(two_roads) -> None:
    """Every mode found in both runs (frequency within 2 %, MAC >= 0.9) agrees at 95 % with
    the combined segment uncertainty (Student t, 5 dof); at least three modes are common, the
    first torsion and the 15.6 Hz mode among them. The contrast: the same runs' band
    energies of the vertical body accelerations differ (median |ln ratio|) ten times more
    than any common mode's frequency does (|ln ratio|)."""
    (a, ta), (b, tb) = two_roads
    common = []
    for m in a.oma.modes:
        j = int(np.argmin([abs(n.frequency_hz - m.frequency_hz) for n in b.oma.modes]))
        n = b.oma.modes[j]
        if abs(n.frequency_hz / m.frequency_hz - 1) <= 0.02 and mac(m.shape, n.shape) >= 0.9:
            common.append((m, n))
    found = [(m.frequency_hz, n.frequency_hz) for m, n in common]
    assert len(common) >= 3 and {round(m.frequency_hz) for m, _ in common} >= {7, 16}, found
    for m, n in common:
        sigma = np.hypot(m.frequency_std_hz, n.frequency_std_hz)
        assert np.isfinite(sigma) and sigma < 0.01 * m.frequency_hz
        assert abs(m.frequency_hz - n.frequency_hz) <= T95_5DOF * sigma, (m, n)
    names = [c for c in ta.names if c.startswith("AC") and c.endswith("Z")]
    ea = band_energies(welch_psd(ta.select(names).data, ta.sample_rate))
    eb = band_energies(welch_psd(tb.select(names).data, tb.sample_rate))
    energy_change = float(np.median(np.abs(np.log(ea / eb))))
    frequency_change = max(abs(np.log(m.frequency_hz / n.frequency_hz)) for m, n in common)
    assert energy_change > 10 * frequency_change, (energy_change, frequency_change)
