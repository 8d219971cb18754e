r"""Other basins of the named cause's fit: parameter sets the band energies cannot tell apart.

A Levenberg-Marquardt fit finds the minimum of the basin it starts in. Where two parameter sets
explain the data about equally well, an interval around one of them is confidently wrong. On
the realistic suite's rotated ACFNH triad (truth rx 0, ry -11.2, rz 7.2 deg with its
installation) the fit from the best screening point stopped at (-0.6, 2.1, 25.7) with whitened
RSS 167.8, while (0, -11.2, 7.2) leaves 166.3 and (0, -11.2, 0) 164.4: a tilt about y and a
turn about z move the triad's three band energies alike.

So the named cause's fit is restarted (:func:`restart_points`) from the best screening design
points outside its basin -- at most ``starts`` of them, each at least ``separation`` coded
units (infinity norm) from the fit and from each other --, and every distinct minimum whose
whitened RSS is within the margin of the joint confidence region of the best,

.. math:: \mathrm{RSS}_b - \mathrm{RSS}_{best} \le s^2 \chi^2_{k}(\mathrm{level}), \qquad
          s^2 = \max\big(1,\ \mathrm{RSS}_{best} / (n - k)\big)

(:func:`within_margin`), is a basin the data do not exclude. The best minimum becomes the fit
(the one refined on the ensemble mean and adopted); each parameter's interval is widened by the
other basins' distance (:func:`widened_std`),

.. math:: \sigma_i' = \sigma_i + \max_b |\theta_{b,i} - \theta_i| / z, \qquad z = 1.96,

so that the reported :math:`\theta_i \pm z \sigma_i'` holds every basin's value with its own
:math:`\pm z \sigma_i`. The basins' values are reported with the parameter (``basins``).

Cost: one LM fit per restart (a rotated sensor's costs no simulation: its effect acts on the
recorded outputs only). The CCF route (a quadratic surface optimised from every design point)
and the integer ladder are not restarted.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from coach_rig_ros.config import ConfigModel

Z_95 = 1.959963984540054
"""Two-sided 95 % normal quantile: the reported interval is value +- Z_95 std."""


@dataclass(frozen=True)
class BasinConfig(ConfigModel):
    """``basins`` of ``config/diagnosis.yaml``: LM restarts of the named cause (0: none), their
    least ``separation`` (coded, infinity norm) from the fit and from each other, and the
    ``level`` of the joint confidence region whose margin keeps a basin."""

    starts: int = 2
    separation: float = 0.25
    level: float = 0.95

    def validate(self) -> None:
        if self.starts < 0:
            raise ValueError(f"basins.starts must be >= 0, got {self.starts}")
        if not 0.0 < self.separation <= 2.0:
            raise ValueError(f"basins.separation must be in (0, 2], got {self.separation}")
        if not 0.0 < self.level < 1.0:
            raise ValueError(f"basins.level must be in (0, 1), got {self.level}")


def distinct(a: np.ndarray, b: np.ndarray, separation: float) -> bool:
    """Two coded points at least ``separation`` apart (infinity norm)."""
    return float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float)))) >= separation


def restart_points(points: np.ndarray, rss: np.ndarray, fitted: np.ndarray, starts: int,
                   separation: float) -> list[np.ndarray]:
    """Up to ``starts`` of the coded design ``points`` ``(m, k)``, lowest ``rss`` first, each
    at least ``separation`` from ``fitted`` and from the ones already taken."""
    taken: list[np.ndarray] = []
    for i in np.argsort(np.asarray(rss, dtype=np.float64), kind="stable"):
        p = np.asarray(points[i], dtype=np.float64)
        if len(taken) == starts:
            break
        if distinct(p, fitted, separation) and all(distinct(p, q, separation) for q in taken):
            taken.append(p)
    return taken


def within_margin(best_rss: float, rss: Sequence[float], n: int, k: int,
                  level: float) -> np.ndarray:
    """Which ``rss`` are within the joint confidence region's margin of ``best_rss``
    (module docstring; ``n`` residuals, ``k`` parameters)."""
    s2 = max(1.0, float(best_rss) / max(n - k, 1))
    return np.asarray(rss, dtype=np.float64) - float(best_rss) <= s2 * chi2.ppf(level, k)


def widened_std(std: np.ndarray, value: np.ndarray, others: Sequence[np.ndarray]
                ) -> np.ndarray:
    """Standard deviations widened by the other basins' distance (module docstring)."""
    s = np.asarray(std, dtype=np.float64)
    if not others:
        return s
    far = np.max(np.abs(np.asarray(others, dtype=np.float64) - np.asarray(value, float)),
                 axis=0)
    return s + far / Z_95


__all__ = ["Z_95", "BasinConfig", "distinct", "restart_points", "widened_std",
           "within_margin"]
