"""Time domain discrepancy index (thesis 2.10.2, eq. 55-57)."""

from __future__ import annotations

import numpy as np


def tddi(measured: np.ndarray, simulated: np.ndarray) -> np.ndarray:
    r"""TDDI per channel, :math:`G = \sqrt{\sum (a-f)^2 / \sum (a-\bar a)^2}`.

    ``a`` is the measured and ``f`` the simulated signal (samples x channels, or 1-D). Identical
    signals give 0; a sine against its antiphase copy gives 2 (the thesis's stated property);
    a zero simulation gives about 1. Target in the thesis: G <= 0.3.
    """
    a = np.asarray(measured, dtype=np.float64)
    f = np.asarray(simulated, dtype=np.float64)
    if a.shape != f.shape:
        raise ValueError(f"tddi: measured shape {a.shape} != simulated shape {f.shape}")
    num = np.sum((a - f) ** 2, axis=0)
    den = np.sum((a - a.mean(axis=0)) ** 2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.sqrt(num / den)
