"""Static equilibrium of the assembly with the spindles held; axle loads.

Static equilibrium (:func:`static_equilibrium`): spindles held at their design position
(``d = 0``), the nonlinear problem ``D_K z + Bᵀ F(B z) = f_g`` is solved by Newton together
with the air-spring levelling: one unknown static gauge pressure per levelling circuit and the
constraint "mean stroke of the circuit's bags = 0" (the levelling valves restore design ride
height). The longitudinal/lateral rods beyond a statically determinate set are zeroed, as a rig
zeroes its horizontal actuators on the vehicle at rest. Axle loads are the rod reactions; they
follow from statics, i.e. from the masses and CoGs of body and parts, and are checked against
the configured targets (:func:`~.config.required_body_mass_properties` gives the body mass and
CoG the structure model must be tuned to).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from coach_rig_ros.vehicle.assembly.config import AXES, TargetsConfig
from coach_rig_ros.vehicle.assembly.model import Assembly, AssemblyError
from coach_rig_ros.vehicle.force_elements import KIND_AIRSPRING, eval_laws


@dataclass(frozen=True)
class StaticSolution:
    """Static equilibrium under gravity with the spindles held.

    Attributes:
        assembly: the assembly with the levelled air-spring pressures (use this one).
        z: (n,) static state; strokes, forces: (m,) row coordinates and forces.
        pressures: (circuit, static gauge pressure [Pa]).
        wheel_loads: (wheel, (3,) force of the spindle support on the wheel [N]).
        axle_loads: (front, rear) vertical loads [kg] (= N / g).
        total_mass [kg], cog (3,) [m] of the whole vehicle (design positions).
        iterations: Newton iterations used.
    """

    assembly: Assembly
    z: np.ndarray
    strokes: np.ndarray
    forces: np.ndarray
    pressures: tuple[tuple[str, float], ...]
    wheel_loads: tuple[tuple[str, np.ndarray], ...]
    axle_loads: tuple[float, float]
    total_mass: float
    cog: np.ndarray
    iterations: int

    def axle_load_errors(self, targets: TargetsConfig) -> tuple[float, float]:
        """Relative errors (front, rear) against the configured axle loads."""
        return (self.axle_loads[0] / targets.front_axle_load - 1.0,
                self.axle_loads[1] / targets.rear_axle_load - 1.0)

    def check(self, targets: TargetsConfig) -> None:
        """Raise :class:`AssemblyError` when an axle load misses its target by > tolerance."""
        ef, er = self.axle_load_errors(targets)
        if max(abs(ef), abs(er)) > targets.tolerance:
            raise AssemblyError(
                f"static axle loads {self.axle_loads[0]:.1f}/{self.axle_loads[1]:.1f} kg miss "
                f"targets.front_axle_load/rear_axle_load {targets.front_axle_load:.1f}/"
                f"{targets.rear_axle_load:.1f} kg by {100 * ef:+.2f}/{100 * er:+.2f} % "
                f"(tolerance {100 * targets.tolerance:.2f} %); body mass "
                f"{self.assembly.body.mass:.1f} kg, vehicle CoG x {self.cog[0]:.3f} m")


def _rod_loads(a: Assembly, forces: np.ndarray) -> dict[str, np.ndarray]:
    loads = {w.name: np.zeros(3) for w in a.wheels}
    for i in np.flatnonzero(a.input_index >= 0):
        w, _, axis = a.input_names[a.input_index[i]].partition("_")
        loads[w][AXES.index(axis)] += -forces[i]
    return loads


def _released_rods(a: Assembly) -> list[int]:
    """Horizontal rods released in the static solve: all x/y rods except a statically
    determinate set holding fore-aft, lateral and yaw: the first x rod plus two y rods at
    different x (e.g. one per axle), else one y rod plus a second x rod at a different y."""
    rods = [int(i) for i in np.flatnonzero(a.input_index >= 0)]
    centre = {w.name: np.asarray(w.centre, dtype=float) for w in a.wheels}
    info = {}
    for i in rods:
        wheel, _, axis = a.input_names[a.input_index[i]].partition("_")
        info[i] = (axis, centre[wheel])
    xs = [i for i in rods if info[i][0] == "x"]
    ys = [i for i in rods if info[i][0] == "y"]
    keep: set[int] = set(xs[:1])
    pair = next(((p, q) for k, p in enumerate(ys) for q in ys[k + 1:]
                 if abs(info[p][1][0] - info[q][1][0]) > 1e-6), None)
    if pair is not None:
        keep |= set(pair)
    else:
        keep |= set(ys[:1])
        if xs:
            second = next((q for q in xs[1:]
                           if abs(info[q][1][1] - info[xs[0]][1][1]) > 1e-6), None)
            if second is not None:
                keep.add(second)
    return [i for i in xs + ys if i not in keep]


def static_equilibrium(a: Assembly, levelling: bool = True, tol: float = 1e-9,
                       max_iter: int = 60, zero_horizontal: bool = True) -> StaticSolution:
    """Newton solution of the static problem with the spindles held (module docstring).

    ``zero_horizontal``: as a rig zeroes its longitudinal/lateral actuators on the vehicle at
    rest, the x/y rods beyond a statically determinate set are released during the solve and
    then get a preload ``F0 = -k s_static`` (reference position = static spindle position), so
    they carry no static force; the vertical rods carry the wheel loads.
    """
    n, m = a.n_dof, a.n_rows
    laws = a.laws
    par = laws.par.copy()
    released = _released_rods(a) if zero_horizontal else []
    saved = par[released, :3].copy()
    par[released, :3] = 0.0
    circuits = a.levelling if levelling else ()
    nc = len(circuits)
    for _, idx in circuits:
        for i in idx:
            if laws.kind[i] != KIND_AIRSPRING:
                raise AssemblyError(f"levelling row {a.rows[i].name} is not an air spring")
    p = np.array([par[idx[0], 0] - par[idx[0], 1] for _, idx in circuits])
    Bd = a.B.toarray()
    z = np.zeros(n)
    zero = np.zeros(m)
    scale = float(np.max(np.abs(a.gravity_force)))
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        for c, (_, idx) in enumerate(circuits):
            for i in idx:
                par[i, 0] = p[c] + par[i, 1]
        s = Bd @ z
        f, kt, ct = np.zeros(m), np.zeros(m), np.zeros(m)
        eval_laws(laws.kind, par, laws.tab_x, laws.tab_y, laws.tab_m, s, zero, f, kt, ct)
        R = np.concatenate([a.stiffness * z + Bd.T @ f - a.gravity_force,
                            [np.mean(s[list(idx)]) for _, idx in circuits]])
        J = np.zeros((n + nc, n + nc))
        J[:n, :n] = np.diag(a.stiffness) + Bd.T @ (kt[:, None] * Bd)
        for c, (_, idx) in enumerate(circuits):
            for i in idx:
                pp = par[i]
                vol = pp[2] + pp[3] * s[i] - 0.5 * pp[4] * s[i] ** 2
                dfdp = -((pp[2] / vol) ** pp[5]) * (pp[3] - pp[4] * s[i])
                J[:n, n + c] += Bd[i] * dfdp
                J[n + c, :n] += Bd[i] / len(idx)
        try:
            dx = np.linalg.solve(J, -R)
        except np.linalg.LinAlgError as exc:
            raise AssemblyError("static equilibrium: singular tangent stiffness (a part is not "
                                "held by its elements)") from exc
        z += dx[:n]
        p += dx[n:]
        if np.max(np.abs(R[:n])) < tol * scale and np.max(np.abs(dx[:n])) < 1e-9 * (
                1.0 + np.max(np.abs(z))):
            break
    else:
        raise AssemblyError(f"static equilibrium did not converge in {max_iter} iterations "
                            f"(residual {np.max(np.abs(R[:n])):.3g} N)")
    s = Bd @ z
    par[released, :3] = saved
    par[released, 2] = -par[released, 0] * s[released]
    new_laws = dataclasses.replace(laws, par=par)
    aa = a.with_laws(new_laws)
    f, _, _ = aa.row_forces(z, np.zeros(n))
    loads = _rod_loads(aa, f)
    front = sum(v[2] for k, v in loads.items() if k.startswith("F")) / a.gravity
    rear = sum(v[2] for k, v in loads.items() if k.startswith("R")) / a.gravity
    masses = [a.body.mass] + [pt.mass for pt in a.parts]
    cogs = [np.asarray(a.body.cog, float)] + [np.asarray(pt.cog, float) for pt in a.parts]
    mt = float(sum(masses))
    cog = sum(mm * cc for mm, cc in zip(masses, cogs, strict=True)) / mt
    return StaticSolution(aa, z, s, f, tuple((c, float(pc)) for (c, _), pc in
                                               zip(circuits, p, strict=True)),
                          tuple(loads.items()), (float(front), float(rear)), mt,
                          np.asarray(cog), it)
