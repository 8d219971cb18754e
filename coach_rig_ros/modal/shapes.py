r"""Mode-shape comparison: modal assurance criterion (MAC), modal phase collinearity (MPC).

Shapes are complex vectors at the sensors (one entry per channel). For two shapes
:math:`\phi_a, \phi_b`

.. math:: \mathrm{MAC}(\phi_a, \phi_b) = \frac{|\phi_a^H \phi_b|^2}
          {(\phi_a^H \phi_a)(\phi_b^H \phi_b)} \in [0, 1],

insensitive to the shapes' scale and (complex) phase: 1 for collinear shapes, 0 for orthogonal
ones. The MPC measures how *real* (normal-mode-like) a complex shape is. With the real and
imaginary parts :math:`x, y` of the shape and the eigenvalues :math:`\lambda_1 \ge \lambda_2 \ge 0`
of their 2x2 scatter matrix :math:`[[x^T x, x^T y], [x^T y, y^T y]]`

.. math:: \mathrm{MPC} = \left(\frac{\lambda_1 - \lambda_2}{\lambda_1 + \lambda_2}\right)^2
          \in [0, 1],

1 for a shape whose entries all lie on one line through the origin of the complex plane (a
proportionally damped, standing-wave mode; Pappa's MPC in its eigenvalue form) and 0 for a
travelling-wave-like shape with equal real and imaginary scatter.
"""

from __future__ import annotations

import numpy as np


def mac_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """MAC of every column of ``a`` (l, m) against every column of ``b`` (l, n): (m, n)."""
    a = np.atleast_2d(np.asarray(a, dtype=complex).T).T
    b = np.atleast_2d(np.asarray(b, dtype=complex).T).T
    if a.shape[0] != b.shape[0]:
        raise ValueError(f"mac_matrix: shapes have {a.shape[0]} and {b.shape[0]} entries")
    cross = np.abs(a.conj().T @ b) ** 2
    na = np.real(np.sum(a.conj() * a, axis=0))
    nb = np.real(np.sum(b.conj() * b, axis=0))
    den = np.outer(na, nb)
    return np.divide(cross, den, out=np.zeros_like(cross), where=den > 0)


def mac(a: np.ndarray, b: np.ndarray) -> float:
    """MAC of two shapes (1-D vectors of equal length)."""
    return float(mac_matrix(np.asarray(a)[:, None], np.asarray(b)[:, None])[0, 0])


def mpc(shape: np.ndarray) -> float:
    """Modal phase collinearity of a complex shape (1 = real/normal mode, module docstring)."""
    z = np.asarray(shape, dtype=complex)
    x, y = z.real, z.imag
    s = np.array([[x @ x, x @ y], [x @ y, y @ y]])
    lam = np.linalg.eigvalsh(s)
    tot = float(lam[0] + lam[1])
    return float(((lam[1] - lam[0]) / tot) ** 2) if tot > 0 else 0.0


def normalised(shapes: np.ndarray) -> np.ndarray:
    """Shapes (one vector, or (l, m) columns) rotated so each one's largest entry is real
    positive, scaled to unit 2-norm (zero shapes are returned unchanged)."""
    z = np.asarray(shapes, dtype=complex)
    cols = z.reshape(z.shape[0], -1)
    top = cols[np.argmax(np.abs(cols), axis=0), np.arange(cols.shape[1])]
    safe = np.where(top == 0, 1.0, top)
    cols = cols * (np.abs(safe) / safe)[None, :]
    norm = np.linalg.norm(cols, axis=0)
    cols = cols / np.where(norm == 0, 1.0, norm)[None, :]
    return cols.reshape(z.shape)


__all__ = ["mac", "mac_matrix", "mpc", "normalised"]
