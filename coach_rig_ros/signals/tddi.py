r"""Time domain discrepancy index, TDDI (Forsén 1999; thesis 2.10.2, eq. 55-57).

Per channel ``j`` with measured samples :math:`a_{i,j}` and simulated :math:`f_{i,j}`
(same rate and length ``N``):

.. math::

    G(j) = \sqrt{\frac{\sum_i (a_{i,j} - f_{i,j})^2}{\sum_i (a_{i,j} - \bar a_j)^2}}
    \qquad (55), \qquad
    \bar a_j = \frac{1}{N}\sum_i a_{i,j} \qquad (56), \qquad
    TDDI_m = \frac{1}{q}\sum_j G(j) \qquad (57)

The thesis's text names the simulated signal ``a`` and the measured ``f``; this module normalises
by the **measured** signal's variance (a = measured, f = simulated), the reading under which the
thesis's stated properties hold: identical signals give 0, a sine against its 180-degree-shifted
copy gives :math:`\sqrt{\sum (2a)^2 / \sum a^2} = 2`, and a zero simulation gives 1 (so a value
above 1 is worse than predicting nothing). Target :math:`G \le 0.3` (Forsén; the repeatability of
physical rig tests). Not meaningful for long proving-ground runs where small speed differences
shift the phase.
"""

from __future__ import annotations

import numpy as np

from coach_rig_ros.errors import CoachRigError

TDDI_TARGET = 0.3
"""Forsén's target, G <= 0.3 (thesis 2.10.2)."""


class TDDIError(CoachRigError):
    """Measured and simulated arrays cannot be compared."""


def tddi(measured: np.ndarray, simulated: np.ndarray) -> np.ndarray:
    r"""TDDI per channel, eq. (55)-(56): :math:`G = \sqrt{\sum (a-f)^2 / \sum (a-\bar a)^2}`.

    ``measured`` (a) and ``simulated`` (f): samples x channels (result per channel), or 1-D
    (result a 0-d array). A flat measured channel (zero variance) gives ``inf`` (``nan`` if the
    simulation equals it), never a made-up number.
    """
    a = np.asarray(measured, dtype=np.float64)
    f = np.asarray(simulated, dtype=np.float64)
    if a.shape != f.shape:
        raise TDDIError(f"tddi: measured shape {a.shape} != simulated shape {f.shape}")
    if a.shape[0] < 2:
        raise TDDIError(f"tddi: need at least 2 samples, got shape {a.shape}")
    num = np.sum((a - f) ** 2, axis=0)
    den = np.sum((a - a.mean(axis=0)) ** 2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.sqrt(num / den)


def mean_tddi(g: np.ndarray) -> float:
    """Mean TDDI over channels, eq. (57), :math:`TDDI_m = \\frac{1}{q}\\sum_j G(j)`."""
    g = np.asarray(g, dtype=np.float64).ravel()
    if g.size == 0:
        raise TDDIError("mean_tddi: no channels")
    return float(np.mean(g))
