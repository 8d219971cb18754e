"""Fixtures shared by the format tests."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.timehistory import TimeHistory


@pytest.fixture
def history() -> TimeHistory:
    rng = np.random.default_rng(42)
    n = 1500
    t = np.arange(n) / 512.0
    data = np.column_stack([0.3 * np.sin(2 * np.pi * 3 * t) + 0.01 * rng.normal(size=n),
                            25.0 * rng.normal(size=n),
                            4000.0 * np.cos(2 * np.pi * 1.5 * t),
                            np.zeros(n)])
    return TimeHistory(("ACFNHX", "DFAHZ", "FFAVZ", "TCX03_HB"), ("g", "mm", "N", "um/m"),
                       512.0, data, 0, "fixture")
