"""Shared test set-up: DDS isolation (localhost discovery, a private domain per test run), and
a counter of the Craig-Bampton eigen-solutions."""

from __future__ import annotations

import os
from typing import Any

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
# Every test run gets its own ROS_DOMAIN_ID unless one is set, so parallel runs never cross.
# Domains <= 100 keep Fast DDS's ports (7400 + 250 * domain + ...) below Linux's ephemeral port
# range (32768+), where they could collide with other sockets.
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))


@pytest.fixture
def eigen_solutions(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The mode counts of every fixed-interface eigen-solution
    (``craig_bampton.reduction.fixed_interface_modes``) made while the test runs, in order.

    Patched in :mod:`coach_rig_ros.structure.craig_bampton.reduction`, where ``reduce`` looks
    the name up at call time (the package's re-export is not called)."""
    from coach_rig_ros.structure.craig_bampton import reduction as cb_reduction

    calls: list[int] = []
    solve = cb_reduction.fixed_interface_modes

    def counted(K_ii: Any, M_ii: Any, n_modes: int, cutoff_hz: Any, sigma_hz: float) -> Any:
        calls.append(n_modes)
        return solve(K_ii, M_ii, n_modes, cutoff_hz, sigma_hz)

    monkeypatch.setattr(cb_reduction, "fixed_interface_modes", counted)
    return calls
