"""A linear system whose modes are known exactly: a chain of masses and springs with
Rayleigh-plus-local damping, driven by white force noise, sampled as accelerations.

The exact complex modes come from the first-order form's eigenproblem; the response is the
exact zero-order-hold discretisation of the state-space model (force held over a sample).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg


@dataclass(frozen=True, eq=False)
class Chain:
    """M, C, K (n, n) and their exact complex modes (frequency [Hz], damping, shapes (n, m))."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray

    def state_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """First-order (A, B): state [x; v], inputs the forces at the masses."""
        n = self.M.shape[0]
        minv = np.linalg.inv(self.M)
        a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ self.K, -minv @ self.C]])
        return a, np.vstack([np.zeros((n, n)), minv])

    def modes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = self.M.shape[0]
        a, _ = self.state_matrices()
        mu, v = scipy.linalg.eig(a)
        keep = mu.imag > 0
        mu, v = mu[keep], v[:, keep]
        order = np.argsort(np.abs(mu))
        mu, v = mu[order], v[:, order]
        # acceleration shape = mu^2 * displacement shape: same direction
        return np.abs(mu) / (2 * np.pi), -mu.real / np.abs(mu), v[:n]

    def simulate(self, duration_s: float, sample_rate: float, seed: int,
                 noise: float = 0.0) -> np.ndarray:
        """Accelerations (N, n) under independent unit white forces at every mass."""
        n = self.M.shape[0]
        minv = np.linalg.inv(self.M)
        a, b = self.state_matrices()
        dt = 1.0 / sample_rate
        big = scipy.linalg.expm(np.block([[a, b], [np.zeros((n, 3 * n))]]) * dt)
        ad, bd = big[:2 * n, :2 * n], big[:2 * n, 2 * n:]
        rng = np.random.default_rng(seed)
        steps = round(duration_s * sample_rate)
        f = rng.standard_normal((steps, n))
        x = np.zeros(2 * n)
        out = np.empty((steps, n))
        c_out = np.hstack([-minv @ self.K, -minv @ self.C])
        for k in range(steps):
            out[k] = c_out @ x + minv @ f[k]
            x = ad @ x + bd @ f[k]
        if noise:
            out += noise * np.std(out, axis=0) * rng.standard_normal(out.shape)
        return out


def chain(n: int = 6, mass: float = 1.0, stiffness: float = 4.0e4,
          damping_ratio: float = 0.02) -> Chain:
    """A fixed-free chain of ``n`` equal masses; each mode damped by about ``damping_ratio``
    (modal damping assembled back into physical C, so the modes are real and known)."""
    M = np.eye(n) * mass
    K = stiffness * (2.0 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1))
    K[n - 1, n - 1] = stiffness
    w2, phi = scipy.linalg.eigh(K, M)
    w = np.sqrt(w2)
    modal_c = np.diag(2 * damping_ratio * w)
    inv = np.linalg.inv(phi)
    C = inv.T @ modal_c @ inv
    return Chain(M, C, K)
