"""Small synthetic plants for the iteration tests (3 drives x 6 responses).

A modal MIMO system: modal coordinates ``q_k`` obey
:math:`\\ddot q_k + 2\\zeta_k\\omega_k\\dot q_k + \\omega_k^2 q_k = \\omega_k^2\\,b_k^T u`,
responses :math:`y = C q + D u`. Each mode is a continuous state-space model discretised with
``scipy.signal.cont2discrete`` (zero-order hold) and run with ``lfilter``; the exact discrete
FRF is available for comparison. The nonlinear variant passes every response through a
progressive spring characteristic :math:`F = k\\,x\\,(1 + (x / x_0)^2)`.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

FREQS_HZ = (4.0, 9.0, 15.0, 24.0)
ZETAS = (0.2, 0.2, 0.2, 0.2)


class ModalPlant:
    """Linear 3-drive, 6-response modal plant sampled at ``fs``."""

    def __init__(self, fs: float, seed: int = 3, n_drives: int = 3, n_resp: int = 6) -> None:
        rng = np.random.default_rng(seed)
        self.fs = fs
        self.B = rng.normal(size=(len(FREQS_HZ), n_drives))  # modal participation
        self.C = rng.normal(size=(n_resp, len(FREQS_HZ)))
        self.D = 0.3 * rng.normal(size=(n_resp, n_drives))
        self.filters = []
        for f, z in zip(FREQS_HZ, ZETAS, strict=True):
            w = 2 * np.pi * f
            a = np.array([[0.0, 1.0], [-(w**2), -2 * z * w]])
            b = np.array([[0.0], [w**2]])
            c = np.array([[1.0, 0.0]])
            d = np.zeros((1, 1))
            ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, d), 1.0 / fs, "zoh")
            num, den = scipy.signal.ss2tf(ad, bd, cd, dd)
            self.filters.append((num[0], den))

    def linear(self, drive: np.ndarray) -> np.ndarray:
        modal_force = drive @ self.B.T  # samples x modes
        q = np.column_stack([scipy.signal.lfilter(b, a, modal_force[:, k])
                             for k, (b, a) in enumerate(self.filters)])
        return q @ self.C.T + drive @ self.D.T

    def __call__(self, drive: np.ndarray) -> np.ndarray:
        return self.linear(drive)

    def frf(self, freq: np.ndarray) -> np.ndarray:
        """Exact discrete FRF ``(nf, n, m)`` at ``freq`` [Hz]."""
        modal = np.column_stack([scipy.signal.freqz(b, a, worN=freq, fs=self.fs)[1]
                                 for b, a in self.filters])  # (nf, modes)
        return np.einsum("rk,fk,km->frm", self.C, modal, self.B) + self.D[None]


class ProgressiveSpringPlant(ModalPlant):
    """The modal plant followed by a progressive spring per response channel."""

    def __init__(self, fs: float, x0: float, seed: int = 3) -> None:
        super().__init__(fs, seed)
        self.x0 = x0

    def __call__(self, drive: np.ndarray) -> np.ndarray:
        x = self.linear(drive)
        return x * (1.0 + (x / self.x0) ** 2)
