"""The integrator's settings, errors and the recorded block
(:mod:`coach_rig_ros.vehicle.integrator`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coach_rig_ros.errors import CoachRigError


class IntegratorError(CoachRigError):
    """Invalid integrator settings or input block (message names the parameter)."""


class SimulationDivergence(IntegratorError):  # noqa: N818 (the name the nodes report)
    """The integration blew up (divergence guard, :class:`Simulator` docstring): NaN/Inf in the
    state, row forces or sensor outputs, Newton non-convergence beyond the tolerated share, or
    runaway energy. The message names the block, the sample and the dof / row / channel."""


@dataclass(frozen=True)
class IntegratorConfig:
    """Output sample rate [Hz], sub-steps per sample, HHT α ∈ [-1/3, 0], Newton relative force
    tolerance and iteration limit, and the frequency [Hz] above which body modes are handled
    quasi-statically (None: all modes dynamic).

    Divergence guard (:mod:`.guard`): ``newton_miss_fraction`` and ``newton_miss_grace``
    (sub-steps that missed the Newton tolerance since the last reset may number at most
    ``grace + fraction x sub-steps``), ``energy_factor`` and ``energy_floor`` [J] (the
    mechanical energy may reach at most ``factor x (floor + E_0 + W_in)``, with ``E_0`` the
    energy bound of the start state and ``W_in`` the work the input can have supplied) and
    ``max_energy`` [J] (absolute bound)."""

    sample_rate: float = 512.0
    substeps: int = 3
    alpha: float = -0.02
    newton_tol: float = 1e-6
    newton_max_iter: int = 30
    quasi_static_above_hz: float | None = 200.0
    newton_miss_fraction: float = 0.01
    newton_miss_grace: int = 30
    energy_factor: float = 100.0
    energy_floor: float = 1.0e4
    max_energy: float = 1.0e7

    def __post_init__(self) -> None:
        if not self.sample_rate > 0:
            raise IntegratorError(f"sample_rate must be > 0, got {self.sample_rate}")
        if self.substeps < 1:
            raise IntegratorError(f"substeps must be >= 1, got {self.substeps}")
        if not -1.0 / 3.0 <= self.alpha <= 0.0:
            raise IntegratorError(f"alpha must lie in [-1/3, 0], got {self.alpha}")
        if self.quasi_static_above_hz is not None and not self.quasi_static_above_hz > 0:
            raise IntegratorError("quasi_static_above_hz must be > 0 or None")
        if not self.newton_tol > 0 or self.newton_max_iter < 1:
            raise IntegratorError("newton_tol must be > 0 and newton_max_iter >= 1")
        if not 0.0 <= self.newton_miss_fraction <= 1.0 or self.newton_miss_grace < 0:
            raise IntegratorError("newton_miss_fraction must lie in [0, 1] and "
                                  "newton_miss_grace be >= 0")
        for name in ("energy_factor", "energy_floor", "max_energy"):
            if not getattr(self, name) > 0:
                raise IntegratorError(f"{name} must be > 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class RawBlock:
    """Recorded states of one block, one row per output sample: z, ż, z̈ (samples x n), row
    coordinates s = B z (raw, prescribed input not subtracted), row forces F (samples x m),
    the input d (samples x n_inputs) and, in road mode, the wheel-centre forces of the tyre
    hook (samples x n_wheels x 3) [N] (``None`` in rig mode: the rod forces are the spindle
    forces). Quasi-static body modes: z from q_s = Ω_s⁻²(g_s − B_sᵀF), ż and z̈ zero."""

    z: np.ndarray
    zd: np.ndarray
    zdd: np.ndarray
    s: np.ndarray
    forces: np.ndarray
    inputs: np.ndarray
    wheel_forces: np.ndarray | None = None
