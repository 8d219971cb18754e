"""The proving-ground coupling of the integrator: the wheel states a tyre model sees, the
compiled one-sample road step (:func:`road_sample`) and the records a compiled road loop
fills (:mod:`coach_rig_ros.vehicle.vpg`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from coach_rig_ros.vehicle.integrator.hht import (
    BlockRecord,
    HHTSettings,
    HHTState,
    Operators,
    hht_block,
)


class RoadRecord(NamedTuple):
    """Record arrays of a compiled road loop, one row per output sample: dynamic z, ż, z̈,
    row strokes and forces, Newton misses and worst row (the kernel's ``rec_*``), the external
    forces on the dynamic dofs and the wheel-centre forces (samples x wheels x 3) [N]."""

    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    s: np.ndarray
    forces: np.ndarray
    misses: np.ndarray
    worst_row: np.ndarray
    fext: np.ndarray
    wheel_forces: np.ndarray


class RoadKernel(NamedTuple):
    """:meth:`Simulator.road_kernel`: wheel operators on the dynamic dofs (wheels x 3 x
    n_dyn), the steer dof of each wheel in the dynamic dofs (-1: none), the (zero) rod input of
    one sample, the arguments of :func:`hht_block` between ``fext`` and its record arrays, the
    record, the simulator's sample count at the start, its sample rate [Hz] and the dynamic
    state z, ż (the arrays the kernel updates in place)."""

    wheel_ops: np.ndarray
    steer_dof: np.ndarray
    zero_inputs: np.ndarray
    args: tuple[HHTSettings, Operators, HHTState]
    record: RoadRecord
    first_sample: int
    sample_rate: float
    x: np.ndarray
    v: np.ndarray


@numba.njit(cache=True)
def wheel_state(x: np.ndarray, v: np.ndarray, wheel_ops: np.ndarray, steer_dof: np.ndarray,
                pos: np.ndarray, vel: np.ndarray, steer: np.ndarray) -> None:
    """Wheel-centre states of :class:`WheelStates` from the dynamic state: pos = W x,
    vel = W ż per wheel [m, m/s], steer = the steer dof's displacement [rad] (0: none)."""
    nd = wheel_ops.shape[2]
    for w in range(wheel_ops.shape[0]):
        for c in range(3):
            p = 0.0
            q = 0.0
            for i in range(nd):
                p += wheel_ops[w, c, i] * x[i]
                q += wheel_ops[w, c, i] * v[i]
            pos[w, c] = p
            vel[w, c] = q
        j = steer_dof[w]
        steer[w] = x[j] if j >= 0 else 0.0


@numba.njit(cache=True)
def road_sample(k: int, wheel_forces: np.ndarray, wheel_ops: np.ndarray,
                zero_inputs: np.ndarray, args: tuple[HHTSettings, Operators, HHTState],
                rec: RoadRecord) -> tuple[int, int]:
    """Advance one output sample (row ``k`` of ``rec``) in road mode with the wheel-centre
    forces (wheels x 3) [N] held over it: f_ext = Σ_w W_wᵀ f_w, then :func:`hht_block`. Returns
    (Newton failures, iterations)."""
    fext = rec.fext[k:k + 1]
    nd = wheel_ops.shape[2]
    for i in range(nd):
        acc = 0.0
        for w in range(wheel_ops.shape[0]):
            for c in range(3):
                acc += wheel_ops[w, c, i] * wheel_forces[w, c]
        fext[0, i] = acc
    for w in range(wheel_ops.shape[0]):
        for c in range(3):
            rec.wheel_forces[k, w, c] = wheel_forces[w, c]
    settings, ops, state = args
    return hht_block(zero_inputs, fext, settings, ops, state,
                     BlockRecord(rec.x[k:k + 1], rec.v[k:k + 1], rec.a[k:k + 1], rec.s[k:k + 1],
                                 rec.forces[k:k + 1], rec.misses[k:k + 1],
                                 rec.worst_row[k:k + 1]))


@dataclass(frozen=True)
class WheelStates:
    """Wheel-centre states handed to a road/tyre force function: displacement from the design
    position (static deflection included) [m] and velocity [m/s], (n_wheels, 3) in vehicle
    axes, and steer angle (rotation of the wheel carrier about z) [rad], (n_wheels,)."""

    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    steer: np.ndarray


WheelForceFn = Callable[[float, WheelStates], np.ndarray]
"""Road/tyre hook: ``f(t, states) -> (n_wheels, 3)`` forces on the wheel centres [N], vehicle
axes (e.g. tyre contact forces transferred to the wheel centre)."""
