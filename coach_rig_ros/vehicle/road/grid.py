r"""Road height grid: :class:`RoadGrid`, the bilinear lookup kernels (numba).

A road is a **sampled height grid** ``z[i, j]`` [m] over the track coordinates ``s`` (distance
along the track centre line, [m], ``s_i = s0 + i ds``) and ``y`` (lateral position, [m],
rightwards positive like the vehicle y axis, ``y_j = y0 + j dy``), stored as one C-contiguous
float64 array of shape ``(n_s, n_y)`` (samples along axis 0). Heights between nodes are bilinear:

.. math::

    z(s, y) = (1-t_s)(1-t_y) z_{i,j} + t_s (1-t_y) z_{i+1,j} + (1-t_s) t_y z_{i,j+1}
              + t_s t_y z_{i+1,j+1}

with :math:`i = \lfloor (s-s_0)/\Delta s \rfloor`, :math:`t_s = (s-s_0)/\Delta s - i` (same for y);
outside the grid the edge values continue (clamped). :func:`bilinear` is the numba kernel the
vehicle integration loop calls; :meth:`RoadGrid.height` is its vectorised form.

A closed loop (:attr:`RoadGrid.period` > 0, the loop length) wraps the lookups along s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from coach_rig_ros.errors import CoachRigError


class RoadError(CoachRigError):
    """Invalid road/track definition or road lookup; the message names the track/key at fault."""


@numba.njit(cache=True, nogil=True)
def bilinear(z: np.ndarray, s0: float, ds: float, y0: float, dy: float, period: float,
             s: float, y: float, out: np.ndarray) -> None:
    """Bilinear lookup of every channel of ``z`` (n_s, n_y, n_c) at (s, y) into ``out`` (n_c,).

    ``period`` > 0: the road repeats along s with that period (a closed loop; s is wrapped into
    [s0, s0 + period)); 0: clamped at the grid edges (edge values continue). Across y always
    clamped. The kernel of :meth:`RoadGrid.height` and of the tyre's contact grid; call it from a
    numba loop with the grid's flat arrays.
    """
    ns, ny, nc = z.shape
    if period > 0.0:
        s = s0 + (s - s0) % period
    fs = (s - s0) / ds
    fy = (y - y0) / dy
    fs = min(max(fs, 0.0), ns - 1.0)
    fy = min(max(fy, 0.0), ny - 1.0)
    i = min(int(fs), ns - 2) if ns > 1 else 0
    j = min(int(fy), ny - 2) if ny > 1 else 0
    ts = fs - i
    ty = fy - j
    i1 = min(i + 1, ns - 1)
    j1 = min(j + 1, ny - 1)
    for c in range(nc):
        out[c] = ((1.0 - ts) * ((1.0 - ty) * z[i, j, c] + ty * z[i, j1, c])
                  + ts * ((1.0 - ty) * z[i1, j, c] + ty * z[i1, j1, c]))


@numba.njit(cache=True, nogil=True)
def bilinear_many(z: np.ndarray, s0: float, ds: float, y0: float, dy: float, period: float,
                  s: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    """:func:`bilinear` at every (s[k], y[k]) into ``out[k, :]``."""
    for k in range(s.shape[0]):
        bilinear(z, s0, ds, y0, dy, period, s[k], y[k], out[k])


@dataclass(frozen=True)
class RoadGrid:
    """Sampled road heights ``z`` (n_s, n_y) [m] at ``s_i = s0 + i ds``, ``y_j = y0 + j dy``.

    Attributes:
        z: heights [m], C-contiguous float64, samples along s on axis 0.
        s0, ds: first s [m] and spacing along the track [m].
        y0, dy: first y (rightmost is the last; y rightwards positive) [m] and spacing [m].
        curvature: (n_s,) path curvature [1/m] (left turn positive), zeros for a straight track.
        name: label.
        period: 0 for an open road (clamped beyond the ends), or the loop length [m] of a closed
            loop, ``ds (n_s - 1)``: lookups wrap and the last row equals the first.
    """

    z: np.ndarray
    s0: float
    ds: float
    y0: float
    dy: float
    curvature: np.ndarray
    name: str = ""
    period: float = 0.0

    def __post_init__(self) -> None:
        z = np.ascontiguousarray(self.z, dtype=np.float64)
        if z.ndim != 2 or z.shape[0] < 2 or z.shape[1] < 1:
            raise RoadError(f"road {self.name!r}: z must be (n_s >= 2, n_y >= 1), got {z.shape}")
        if not (self.ds > 0 and self.dy > 0):
            raise RoadError(f"road {self.name!r}: ds and dy must be > 0")
        if not np.all(np.isfinite(z)):
            raise RoadError(f"road {self.name!r}: z contains NaN/inf")
        curv = np.ascontiguousarray(self.curvature, dtype=np.float64)
        if curv.shape != (z.shape[0],):
            raise RoadError(f"road {self.name!r}: curvature must have shape ({z.shape[0]},)")
        if self.period != 0.0 and not math.isclose(self.period, self.ds * (z.shape[0] - 1),
                                                    rel_tol=1e-9):
            raise RoadError(f"road {self.name!r}: period must be 0 or ds (n_s - 1) = "
                            f"{self.ds * (z.shape[0] - 1)}, got {self.period}")
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "curvature", curv)

    @property
    def s(self) -> np.ndarray:
        """(n_s,) s coordinates [m]."""
        return self.s0 + self.ds * np.arange(self.z.shape[0])

    @property
    def y(self) -> np.ndarray:
        """(n_y,) y coordinates [m] (ascending, rightwards)."""
        return self.y0 + self.dy * np.arange(self.z.shape[1])

    @property
    def length(self) -> float:
        """Length covered along s [m]."""
        return self.ds * (self.z.shape[0] - 1)

    def height(self, s: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Bilinear height z(s, y) [m], vectorised (broadcasts s and y)."""
        sb, yb = np.broadcast_arrays(np.asarray(s, float), np.asarray(y, float))
        shape = sb.shape
        sf = np.ascontiguousarray(sb.ravel())
        yf = np.ascontiguousarray(yb.ravel())
        out = np.empty((sf.shape[0], 1))
        bilinear_many(self.z[:, :, None], self.s0, self.ds, self.y0, self.dy, self.period, sf,
                      yf, out)
        return out[:, 0].reshape(shape)

    def profile(self, y: float) -> np.ndarray:
        """(n_s,) height along the wheel path at lateral position ``y`` [m] (linear across y)."""
        fy = min(max((y - self.y0) / self.dy, 0.0), self.z.shape[1] - 1.0)
        j = min(int(fy), max(self.z.shape[1] - 2, 0))
        t = fy - j
        j1 = min(j + 1, self.z.shape[1] - 1)
        return (1.0 - t) * self.z[:, j] + t * self.z[:, j1]

