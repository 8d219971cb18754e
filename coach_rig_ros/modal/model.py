r"""The model's modes as a test sees them: complex modes of a linear(ised) state-space model,
their shapes at the accelerometers, what they are made of, and how strongly a given broadband
input makes each of them show at the sensors.

With the eigen-decomposition :math:`A = \Psi \Lambda \Psi^{-1}` of the first-order model
:math:`\dot X = A X + B u` (:class:`~coach_rig_ros.vehicle.linearised.StateSpaceModel`) the
modal coordinates :math:`\eta = \Psi^{-1} X` decouple:
:math:`\dot\eta_r = \mu_r \eta_r + l_r B u` (:math:`l_r` the r-th row of :math:`\Psi^{-1}`).
An acceleration output :math:`y = C_a \ddot z` sees mode ``r`` with the shape
:math:`C_a \psi_{z,r}` (the factor :math:`\mu_r^2` is a scalar: the shape's direction is that
of the displacement part). Under white inputs of unit two-sided density each conjugate pair
contributes :math:`p_r = 2\,\|C_y\psi_r\|^2\,\|l_r B\|^2 / (2|\operatorname{Re}\mu_r|)` to the
total output variance (cross terms between modes neglected); ``observed`` is :math:`p_r` over
the sum over the modes in the band: the share of the response each mode carries, the
"sensors observe it" measure of a test plan. The modal coordinates' responses also give an
exact simulation of the model (:func:`simulate_modal`): each mode is a first-order recursion,
exact for inputs held over a sample.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal as ss

from coach_rig_ros.modal.shapes import normalised
from coach_rig_ros.vehicle.assembly import Assembly, modal_energy
from coach_rig_ros.vehicle.linearised import StateSpaceModel

BODY_GROUPS = ("body_x", "body_y", "body_z", "body_roll", "body_pitch", "body_yaw", "body_flex")


@dataclass(frozen=True, eq=False)
class ModelModes:
    """Complex modes of a model in a band, seen at ``channels``.

    Attributes:
        frequency_hz / damping: (m,) undamped natural frequency |μ|/2π, ratio -Re μ/|μ|.
        shapes: (l, m) complex shapes at the channels (unit norm, largest entry real).
        energy: (m, k) kinetic-energy shares per group (``groups``, e.g. body_flex, parts).
        observed: (m,) share of the band's output variance under the unit white input.
        mu: (m,) the eigenvalues; channels: the shapes' entries.
    """

    frequency_hz: np.ndarray
    damping: np.ndarray
    shapes: np.ndarray
    energy: np.ndarray
    groups: tuple[str, ...]
    observed: np.ndarray
    mu: np.ndarray
    channels: tuple[str, ...]

    def body_share(self) -> np.ndarray:
        """(m,) share of each mode's kinetic energy in the body (rigid + flexible)."""
        idx = [self.groups.index(g) for g in BODY_GROUPS if g in self.groups]
        return np.sum(self.energy[:, idx], axis=1)

    def dominant_group(self, k: int) -> str:
        return self.groups[int(np.argmax(self.energy[k]))]


def _eig(model: StateSpaceModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(μ, right vectors Ψ, rows of Ψ⁻¹) of the whole spectrum."""
    mu, psi = scipy.linalg.eig(model.A)
    return mu, psi, np.linalg.inv(psi)


def model_modes(model: StateSpaceModel, assembly: Assembly, ca: np.ndarray,
                channels: Sequence[str], fmin_hz: float = 0.5,
                fmax_hz: float = 45.0) -> ModelModes:
    """The model's oscillatory modes in ``[fmin_hz, fmax_hz]`` seen through the acceleration
    operator ``ca`` (l, n_dof) at ``channels`` (module docstring)."""
    mu, psi, inv = _eig(model)
    f = np.abs(mu) / (2.0 * np.pi)
    band = (mu.imag > 0) & (f >= fmin_hz) & (f <= fmax_hz)
    n = model.n_dof
    cy = ca @ model.A[n:2 * n]
    power = np.zeros(len(mu))
    gain = np.linalg.norm(inv @ model.B, axis=1) ** 2
    seen = np.linalg.norm(cy @ psi, axis=0) ** 2
    damped = np.abs(mu.real) > 0
    power[damped] = 2.0 * seen[damped] * gain[damped] / (2.0 * np.abs(mu.real[damped]))
    idx = np.nonzero(band)[0]
    idx = idx[np.argsort(f[idx])]
    energy, groups = modal_energy(assembly, psi[:n, idx])
    total = power[idx].sum()
    return ModelModes(f[idx], -mu.real[idx] / np.abs(mu[idx]),
                      normalised(ca @ psi[:n, idx]), energy, groups,
                      power[idx] / total if total > 0 else power[idx], mu[idx],
                      tuple(channels))


def simulate_modal(model: StateSpaceModel, ca: np.ndarray, inputs: np.ndarray,
                   sample_rate: float, fmax_hz: float) -> np.ndarray:
    """Accelerations ``ca @ z̈`` (samples, l) of the model under ``inputs`` (samples, n_in) held
    over each sample, summed over the modes up to ``fmax_hz`` and the real poles (each mode
    exactly: :math:`\\eta_{k+1} = e^{\\mu h}\\eta_k + (e^{\\mu h} - 1)/\\mu\\; l B u_k`), plus
    the direct feedthrough ``ca M⁻¹ B u``. The modes above ``fmax_hz`` are left out: the
    simulated system *is* the sum of the modes it keeps, whose parameters are known exactly."""
    mu, psi, inv = _eig(model)
    n = model.n_dof
    cy = ca @ model.A[n:2 * n]
    keep = np.abs(mu) / (2.0 * np.pi) <= fmax_hz
    h = 1.0 / sample_rate
    y = inputs @ (ca @ model.B[n:2 * n]).T
    kept = np.nonzero(keep)[0]
    drive = inputs @ (inv[kept] @ model.B).T          # (samples, kept modes)
    for j, r in enumerate(kept):
        m = mu[r]
        a = np.exp(m * h)
        g = (a - 1.0) / m if m != 0 else h
        eta = ss.lfilter([0.0, g], [1.0, -a], drive[:, j])
        y += np.real(np.outer(eta, cy @ psi[:, r]))
    return y


__all__ = ["BODY_GROUPS", "ModelModes", "model_modes", "simulate_modal"]
