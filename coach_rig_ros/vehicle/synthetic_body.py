r"""Synthetic :class:`~coach_rig_ros.structure.flexbody.FlexBody` for tests and benchmarks.

Not the coach structure model (that is :mod:`coach_rig_ros.structure`): a body whose modes are
known in closed form, so that the vehicle assembly and integrator can be verified on it.

* Six rigid-body modes, mass-normalised, from mass ``m``, CoG ``c`` and principal inertia
  ``I`` (vehicle axes): translations :math:`u = e_k/\sqrt m` and rotations
  :math:`\theta = e_k/\sqrt{I_k}` about the CoG, :math:`u_p = \theta \times (p - c)`. Their
  gravity participation is :math:`G_{k,k} = \sqrt m` for the translations, zero otherwise.
* Flexible modes of a uniform free-free beam along x (length ``L`` between ``x0`` and ``x1``,
  neutral axis at ``y = 0``, ``z = z_axis``, mass per length :math:`\mu = m/L`, polar mass
  moment per length :math:`I_{xx}/L`), in four families, each mass-normalised
  (:math:`\int \mu w^2 dx = 1`): vertical bending :math:`w(x)` (Euler-Bernoulli,
  :math:`\cosh\beta x + \cos\beta x - \sigma(\sinh\beta x + \sin\beta x)`, :math:`\beta_k L`
  = 4.730, 7.853, …, frequencies :math:`\propto (\beta_k L)^2`), lateral bending, torsion
  :math:`\cos(k\pi\xi/L)` (:math:`f \propto k`) and axial :math:`\cos(k\pi\xi/L)`. Plane
  sections: a point at offset (dy, dz) from the axis gets :math:`u_x = -w' dz - v' dy + a`,
  :math:`u_y = v - \varphi dz`, :math:`u_z = w + \varphi dy`, rotations
  :math:`(\varphi, -w', v')`. Free-free beam modes are mass-orthogonal to translation, so their
  gravity participation is zero. Axial fibre strain at a gauge: :math:`-w'' dz - v'' dy + a'`.
"""

from __future__ import annotations

import math

import numpy as np

from coach_rig_ros.structure.flexbody import FlexBody

# Attachment points (right side; mirrored) and accelerometer positions [m]; what each name
# means and the axes: docs/points.md. These coordinates are the reference values.
_RIGHT_POINTS: dict[str, tuple[float, float, float]] = {
    "FS_{s}_airspring": (0.00, 0.80, 0.95), "FS_{s}_damper": (0.15, 0.70, 1.00),
    "FS_{s}_lca_front": (-0.20, 0.45, 0.55), "FS_{s}_lca_rear": (0.25, 0.45, 0.55),
    "FS_{s}_uca_front": (-0.15, 0.55, 0.85), "FS_{s}_uca_rear": (0.20, 0.55, 0.85),
    "FS_{s}_arb": (0.45, 0.60, 0.70),
    "RA_{s}_airspring_front": (5.75, 0.85, 1.00), "RA_{s}_airspring_rear": (6.45, 0.85, 1.00),
    "RA_{s}_damper_front": (5.85, 0.95, 1.05), "RA_{s}_damper_rear": (6.35, 0.95, 1.05),
    "RA_{s}_lower_link": (5.30, 0.55, 0.55), "RA_{s}_upper_link": (5.50, 0.35, 0.90),
    "RA_{s}_arb": (6.60, 0.55, 0.75),
}


def coach_points() -> dict[str, tuple[float, float, float]]:
    """Named interface points of ``docs/points.md`` plus accelerometer points
    ``AC{F,D,B}{N,O}{H,V}`` (sections F x 0.3, D x 6.1, B x 8.9; N z 0.8, O z 3.3; H y +1.2,
    V y -1.2)."""
    pts: dict[str, tuple[float, float, float]] = {}
    for name, (x, y, z) in _RIGHT_POINTS.items():
        pts[name.format(s="L")] = (x, -y, z)
        pts[name.format(s="R")] = (x, y, z)
    pts["FS_steering"] = (-0.40, -0.60, 0.80)
    pts.update({"PT_mount_FL": (7.40, -0.45, 0.75), "PT_mount_FR": (7.40, 0.45, 0.75),
                "PT_mount_RL": (8.90, -0.45, 0.85), "PT_mount_RR": (8.90, 0.45, 0.85)})
    for sec, x in (("F", 0.3), ("D", 6.1), ("B", 8.9)):
        for lev, z in (("N", 0.8), ("O", 3.3)):
            for side, y in (("H", 1.2), ("V", -1.2)):
                pts[f"AC{sec}{lev}{side}"] = (x, y, z)
    return pts


def coach_gauges() -> dict[str, tuple[float, float, float]]:
    """Strain gauge positions [m] (the gauges named in ``docs/points.md``)."""
    return {"TCX03_HB": (3.5, 1.275, 1.6), "TCX04_VB": (4.5, -1.275, 1.6),
            "TCX04_VF": (2.0, -1.275, 1.6), "TCX09_BAK": (8.5, 1.275, 1.3)}


def _ff_beam_shape(beta_l: float, xi: np.ndarray) -> np.ndarray:
    """Free-free Euler-Bernoulli mode shape at ξ ∈ [0, 1] (numerically stable form)."""
    b = beta_l
    bx = b * xi
    # cosh(bx) - σ sinh(bx) = ½[e^{bx}(1-σ) + e^{-bx}(1+σ)], with 1-σ evaluated stably
    em = math.exp(-b)
    denom = 1.0 - em * em - 2.0 * math.sin(b) * em        # = 2 e^{-b} (sinh b - sin b)
    one_minus = (math.cos(b) - math.sin(b) - em) * 2.0 * em / denom
    sigma = 1.0 - one_minus
    grow = 0.5 * np.exp(bx - b) * (math.cos(b) - math.sin(b) - em) * 2.0 / denom
    hyper = grow + 0.5 * np.exp(-bx) * (1.0 + sigma)
    return hyper + np.cos(bx) - sigma * np.sin(bx)


def _beta_l(k: int) -> float:
    """k-th (1-based) root of cos(βL) cosh(βL) = 1 (free-free bending)."""
    table = (4.730040745, 7.853204624, 10.99560784, 14.13716549, 17.27875966)
    return table[k - 1] if k <= len(table) else (2 * k + 1) * math.pi / 2.0


def synthetic_flexbody(mass: float = 10700.0,
                       cog: tuple[float, float, float] = (3.362, 0.0, 1.30),
                       inertia: tuple[float, float, float] = (1.2e4, 1.42e5, 1.36e5),
                       n_flex: int = 8,
                       points: dict[str, tuple[float, float, float]] | None = None,
                       gauges: dict[str, tuple[float, float, float]] | None = None,
                       x_range: tuple[float, float] = (-2.75, 9.35),
                       first_frequencies_hz: tuple[float, float, float, float] = (
                           10.0, 15.0, 7.0, 60.0),
                       frequencies_hz: np.ndarray | None = None) -> FlexBody:
    """Synthetic body (module docstring) with ``n_flex`` flexible modes (families interleaved in
    order of frequency). ``first_frequencies_hz``: first vertical bending, lateral bending,
    torsion and axial frequencies; ``frequencies_hz`` optionally overrides the flexible
    frequencies (ascending, length ``n_flex``) keeping the shapes."""
    pts = coach_points() if points is None else dict(points)
    gg = coach_gauges() if gauges is None else dict(gauges)
    names = tuple(pts)
    xyz = np.array([pts[n] for n in names], dtype=float)
    gxyz = np.array([gg[n] for n in gg], dtype=float).reshape(-1, 3)
    c = np.asarray(cog, dtype=float)
    inert = np.asarray(inertia, dtype=float)
    x0, x1 = x_range
    L = x1 - x0
    mu = mass / L
    jx = inert[0] / L
    z_axis = c[2]

    # candidate flexible modes: (frequency, family, k)
    cand: list[tuple[float, str, int]] = []
    fvb, flb, ft, fa = first_frequencies_hz
    for k in range(1, n_flex + 1):
        ratio = (_beta_l(k) / _beta_l(1)) ** 2
        cand += [(fvb * ratio, "vb", k), (flb * ratio, "lb", k), (ft * k, "t", k),
                 (fa * k, "a", k)]
    cand.sort()
    chosen = cand[:n_flex]

    grid = np.linspace(0.0, 1.0, 4001)
    xg = x0 + L * grid

    n_q = 6 + n_flex
    npnt = xyz.shape[0]
    phi = np.zeros((npnt, 6, n_q))
    strain = np.zeros((gxyz.shape[0], n_q))
    for k in range(3):
        phi[:, k, k] = 1.0 / math.sqrt(mass)
        e = np.zeros(3)
        e[k] = 1.0 / math.sqrt(inert[k])
        phi[:, 3:6, 3 + k] = e
        phi[:, 0:3, 3 + k] = np.cross(e, xyz - c)
    freqs = np.zeros(n_q)

    def interp(f: np.ndarray, x: np.ndarray) -> np.ndarray:
        return np.interp(x, xg, f)

    for j, (f, fam, k) in enumerate(chosen):
        col = 6 + j
        freqs[col] = f
        if fam in ("vb", "lb"):
            w = _ff_beam_shape(_beta_l(k), grid)
            w /= math.sqrt(np.trapezoid(mu * w * w, xg))
        elif fam == "t":
            w = np.cos(k * math.pi * grid)
            w /= math.sqrt(np.trapezoid(jx * w * w, xg))
        else:
            w = np.cos(k * math.pi * grid)
            w /= math.sqrt(np.trapezoid(mu * w * w, xg))
        dw = np.gradient(w, xg)
        ddw = np.gradient(dw, xg)
        px, dy, dz = xyz[:, 0], xyz[:, 1], xyz[:, 2] - z_axis
        gx, gdy, gdz = gxyz[:, 0], gxyz[:, 1], gxyz[:, 2] - z_axis
        W, dW = interp(w, px), interp(dw, px)
        if fam == "vb":
            phi[:, 0, col] = -dW * dz
            phi[:, 2, col] = W
            phi[:, 4, col] = -dW
            strain[:, col] = -interp(ddw, gx) * gdz
        elif fam == "lb":
            phi[:, 0, col] = -dW * dy
            phi[:, 1, col] = W
            phi[:, 5, col] = dW
            strain[:, col] = -interp(ddw, gx) * gdy
        elif fam == "t":
            phi[:, 1, col] = -W * dz
            phi[:, 2, col] = W * dy
            phi[:, 3, col] = W
        else:
            phi[:, 0, col] = W
            strain[:, col] = interp(dw, gx)
    if frequencies_hz is not None:
        fo = np.asarray(frequencies_hz, dtype=float)
        if fo.shape != (n_flex,):
            raise ValueError(f"frequencies_hz: need {n_flex} values, got {fo.shape}")
        freqs[6:] = np.sort(fo)
    grav = np.zeros((3, n_q))
    for k in range(3):
        grav[k, k] = math.sqrt(mass)
    return FlexBody(frequencies_hz=freqs, n_rigid=6, point_names=names, point_xyz=xyz,
                    point_modes=phi, gauge_names=tuple(gg), gauge_strain_modes=strain,
                    gravity_modes=grav, mass=float(mass), cog=c, inertia=np.diag(inert),
                    n_fe_dof=0, config_hash="synthetic")
