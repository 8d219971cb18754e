r"""Rainflow cycle counting after ASTM E1049-85 (reapproved 2011), sections 5.4.4 and 5.4.5.

Turning points (peaks and valleys) are extracted with numpy (vectorised); the stack procedure
runs in one numba-compiled kernel (``cache=True``), which either stores every cycle
(:func:`rainflow`) or accumulates the pseudo-damage on the fly (:func:`pseudo_damage`, the fused
fast path: no cycle array is materialised).

Turning points (:func:`turning_points`): consecutive equal samples (plateaus) are merged into one
point, a sample is a reversal where the slope changes sign, and the first and last samples are
always kept (the standard treats the ends of the history as reversals).

Stack procedure, ASTM E1049-85 5.4.4 (X = range of the two most recent points, Y = the range
before it, S = starting point)::

    1. read the next peak or valley; if out of data go to 6
    2. fewer than three points: go to 1; form X and Y from the three most recent points
    3. |X| <  |Y|: go to 1;   |X| >= |Y|: go to 4
    4. Y contains S: go to 5; otherwise count Y as one cycle (1.0), discard both points of Y,
       go to 2
    5. count Y as one half cycle (0.5), discard the first point of Y, S moves to the second
       point of Y, go to 2
    6. count every range not yet counted as one half cycle (0.5)

Every counted range ``Y`` between points ``a`` and ``b`` gives ``range = |a - b|``,
``mean = (a + b) / 2`` and ``count`` 1.0 or 0.5.

Residue policies (explicit, selectable with ``residue=``):

* ``"half"`` -- the standard's 5.4.4 as above: ranges that never close (the residue) are counted
  as half cycles. The default.
* ``"repeat"`` -- the history is taken as one period of a repeating load (repeated-residue
  closing): every cycle is closed and counted as 1.0. Implemented as ASTM 5.4.5 ("simplified
  rainflow counting for repeating histories"): the turning points are rotated to start (and end)
  at the peak or valley of greatest absolute value, then steps 1-4 run with every Y counted as
  a full cycle. This gives the same cycles as counting the history once and then the 4-point
  residue concatenated with itself (the scheme of ``fatpack.find_rainflow_ranges`` and Marsh et
  al. 2016), and as the steady state of the repeated history (counting three repetitions minus
  counting two); the tests check both. (When the history ends on a slope that continues into
  its first point, ``fatpack.concatenate_reversals`` 0.7.8 keeps the mid-slope last point and
  drops the first, a true extreme, so fatpack agrees only for histories that end where they
  start.)

The two policies give the same full cycles inside the history and differ only in how the residue
is closed: ``"half"`` has the residue's half cycles, ``"repeat"`` replaces them by the full
cycles that the residue forms with its own repetition.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.signals.damage import SNCurve, sn_weight

Residue = Literal["half", "repeat"]
RESIDUE_POLICIES: tuple[str, ...] = ("half", "repeat")


class RainflowError(CoachRigError):
    """Invalid rainflow input (not 1-D, non-finite samples, unknown residue policy)."""


@dataclass(frozen=True, eq=False)  # holds arrays: no elementwise ==
class Cycles:
    """Rainflow cycles of one signal, in counting order.

    Attributes:
        ranges: cycle ranges ``|a - b|`` (channel unit).
        means: cycle means ``(a + b) / 2`` (channel unit).
        counts: 1.0 for a full cycle, 0.5 for a half cycle.
        residue: the residue policy used (``"half"`` or ``"repeat"``).
    """

    ranges: np.ndarray
    means: np.ndarray
    counts: np.ndarray
    residue: str = "half"

    def __len__(self) -> int:
        return int(self.ranges.size)

    @property
    def total_count(self) -> float:
        """Number of cycles, half cycles counted 0.5."""
        return float(self.counts.sum())

    def aggregate(self) -> Cycles:
        """Cycles with equal (range, mean) merged, counts summed, sorted by range then mean."""
        if len(self) == 0:
            return self
        keys = np.stack([self.ranges, self.means], axis=1)
        uniq, inv = np.unique(keys, axis=0, return_inverse=True)
        counts = np.bincount(inv.ravel(), weights=self.counts, minlength=uniq.shape[0])
        return Cycles(uniq[:, 0].copy(), uniq[:, 1].copy(), counts, self.residue)


def _as_signal(x: np.ndarray, name: str) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise RainflowError(f"{name}: signal must be 1-D, got shape {a.shape}")
    return a


def turning_points(x: np.ndarray, name: str = "signal") -> np.ndarray:
    """Peaks and valleys of ``x`` (first and last sample included), vectorised numpy.

    Plateaus (runs of equal samples) count as one point; points on a monotone slope are dropped.
    A constant signal gives its first sample only. Raises :class:`RainflowError` naming ``name``
    for non-finite samples.
    """
    a = _as_signal(x, name)
    if a.size < 2:
        if a.size and not np.isfinite(a[0]):
            raise RainflowError(f"{name}: non-finite sample")
        return a.copy()
    d = np.diff(a)
    if not np.isfinite(d).all():
        bad = int(np.flatnonzero(~np.isfinite(a))[0])
        raise RainflowError(f"{name}: non-finite sample at index {bad}")
    if not d.all():  # plateaus: keep the first sample of each run of equal values
        keep = np.empty(a.size, dtype=bool)
        keep[0] = True
        np.not_equal(d, 0.0, out=keep[1:])
        a = a[keep]
        if a.size < 2:
            return a[:1].copy()
        d = np.diff(a)
    up = d > 0.0
    rev = np.empty(a.size, dtype=bool)  # rev[i]: keep sample i
    rev[0] = rev[-1] = True
    np.not_equal(up[1:], up[:-1], out=rev[1:-1])
    return np.compress(rev, a)  # several times faster than boolean indexing


def _periodic(tp: np.ndarray) -> np.ndarray:
    """One period of the repeated history, starting and ending at the largest |extreme|.

    ASTM E1049-85 5.4.5 step 1: "arrange the history to start with either the highest peak or
    the lowest valley, whichever is greater in absolute magnitude"; the period is closed by
    repeating that point, and turning points are re-extracted across the junction.
    """
    if tp.size < 2:
        return tp
    hi, lo = int(np.argmax(tp)), int(np.argmin(tp))
    k = hi if abs(tp[hi]) >= abs(tp[lo]) else lo
    cyc = np.concatenate((tp[k:], tp[:k], tp[k:k + 1]))
    return turning_points(cyc)


# Note on numba's on-disk cache: it is keyed on this file, not on the files of the functions it
# calls. After editing ``damage.sn_weight``, touch this file (or clear __pycache__) so the
# kernel is recompiled.
@numba.njit(cache=True, nogil=True)
def _emit(a: float, b: float, c: float, k: int, store: bool, ranges: np.ndarray,
          means: np.ndarray, counts: np.ndarray, beta: float, knee: float) -> float:
    s = abs(a - b)
    if store:
        ranges[k] = s
        means[k] = 0.5 * (a + b)
        counts[k] = c
        return 0.0
    return c * sn_weight(s, beta, knee)


@numba.njit(cache=True, nogil=True)
def _astm_kernel(tp: np.ndarray, closed: bool, store: bool, ranges: np.ndarray,
                 means: np.ndarray, counts: np.ndarray, beta: float,
                 knee: float) -> tuple[int, float]:
    """ASTM E1049-85 5.4.4 (``closed=False``) or 5.4.5 (``closed=True``) on turning points.

    With ``store`` the cycles go to ``ranges/means/counts`` (length >= len(tp) - 1); otherwise
    the Neumaier-compensated pseudo-damage ``sum c * w(range)`` is returned. Returns
    ``(number of cycles, damage)``.
    """
    n = tp.size
    st = np.empty(n, dtype=np.float64)
    lo = 0  # index of the starting point S in st
    hi = 0  # one past the most recent point
    k = 0
    total = 0.0
    comp = 0.0
    for i in range(n):
        st[hi] = tp[i]
        hi += 1
        while hi - lo >= 3:
            x = abs(st[hi - 1] - st[hi - 2])
            y = abs(st[hi - 2] - st[hi - 3])
            if x < y:
                break
            if hi - lo == 3 and not closed:
                term = _emit(st[lo], st[lo + 1], 0.5, k, store, ranges, means, counts,
                             beta, knee)
                lo += 1
            else:
                term = _emit(st[hi - 3], st[hi - 2], 1.0, k, store, ranges, means, counts,
                             beta, knee)
                st[hi - 3] = st[hi - 1]
                hi -= 2
            k += 1
            t = total + term
            if abs(total) >= abs(term):
                comp += (total - t) + term
            else:
                comp += (term - t) + total
            total = t
    for j in range(lo, hi - 1):
        term = _emit(st[j], st[j + 1], 0.5, k, store, ranges, means, counts, beta, knee)
        k += 1
        t = total + term
        if abs(total) >= abs(term):
            comp += (total - t) + term
        else:
            comp += (term - t) + total
        total = t
    return k, total + comp


def _prepare(x: np.ndarray, residue: str, name: str) -> tuple[np.ndarray, bool]:
    if residue not in RESIDUE_POLICIES:
        raise RainflowError(
            f"{name}: unknown residue policy {residue!r}, expected one of {RESIDUE_POLICIES}")
    tp = turning_points(x, name)
    if residue == "repeat":
        return _periodic(tp), True
    return tp, False


def rainflow(x: np.ndarray, residue: Residue = "half", name: str = "signal") -> Cycles:
    """All rainflow cycles of the 1-D signal ``x`` (ASTM E1049-85, see the module docstring).

    Args:
        x: samples (any unit).
        residue: ``"half"`` (5.4.4, residue as half cycles) or ``"repeat"`` (5.4.5, repeating
            history, full cycles only).
        name: channel name for error messages.
    """
    tp, closed = _prepare(x, residue, name)
    m = max(tp.size - 1, 0)
    ranges = np.empty(m, dtype=np.float64)
    means = np.empty(m, dtype=np.float64)
    counts = np.empty(m, dtype=np.float64)
    k, _ = _astm_kernel(tp, closed, True, ranges, means, counts, 6.0, 0.0)
    return Cycles(ranges[:k], means[:k], counts[:k], residue)


_EMPTY = np.empty(0, dtype=np.float64)


def pseudo_damage(x: np.ndarray, curve: SNCurve | None = None, residue: Residue = "half",
                  name: str = "signal") -> float:
    """Fused rainflow + Miner pseudo-damage :math:`D = \\sum n_i w(S_i)` of the signal ``x``.

    Same cycles as :func:`rainflow` (same kernel) but the damage (thesis eq. 60 without ``C``,
    S = range, ``w`` from :func:`coach_rig_ros.signals.damage.sn_weight`) is summed inside the
    kernel, so no cycle arrays are allocated.
    """
    curve = curve or SNCurve()
    tp, closed = _prepare(x, residue, name)
    _, d = _astm_kernel(tp, closed, False, _EMPTY, _EMPTY, _EMPTY, curve.beta,
                        curve.knee_value)
    return float(d)
