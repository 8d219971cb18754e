"""The :class:`Simulator`: state, precomputation and block stepping of the HHT-α scheme of
:mod:`coach_rig_ros.vehicle.integrator` (rig mode, force control, proving-ground mode)."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Protocol

import numpy as np

from coach_rig_ros.vehicle.assembly import Assembly, StaticSolution, static_equilibrium
from coach_rig_ros.vehicle.integrator.config import (
    IntegratorConfig,
    IntegratorError,
    RawBlock,
    SimulationDivergence,
)
from coach_rig_ros.vehicle.integrator.guard import DivergenceGuard
from coach_rig_ros.vehicle.integrator.hht import (
    BlockRecord,
    HHTSettings,
    HHTState,
    Operators,
    hht_block,
    rowwise_affine,
)
from coach_rig_ros.vehicle.integrator.road import (
    RoadKernel,
    RoadRecord,
    WheelForceFn,
    WheelStates,
    wheel_state,
)

if TYPE_CHECKING:
    from coach_rig_ros.vehicle.sensors import SensorSet

QS_FORCE_ERROR = ("external forces on quasi-static body modes are not supported (apply them at "
                  "rigid parts, e.g. the wheel centres)")


class ForceActuators(Protocol):
    """Force-controlled actuators as the integrator sees them (module docstring)."""

    def reset(self) -> None:
        """Servo at rest, limit report emptied."""
        ...

    def force(self, force_command: np.ndarray) -> np.ndarray:
        """Achieved dynamic actuator forces on the spindles along their axes [N] for a block
        of commands (samples x actuators) [N]."""
        ...

    def observe(self, stroke: np.ndarray) -> None:
        """The resulting actuator strokes (spindle displacement along the axes, samples x
        actuators) [m], e.g. for the limit report."""
        ...



class Simulator:
    """Block-by-block simulation of an assembly from its static equilibrium.

    Rig mode: ``step_block(spindle_motion)`` with ``spindle_motion`` (samples x n_inputs), the
    prescribed wheel-centre displacements [m] from the static position in the order
    ``assembly.input_names``; returns the sensor outputs (samples x channels) of ``sensors``.
    Road mode (``mode='road'``: rods removed): ``step_road(n, wheel_force_fn)`` applies the
    tyre forces of the hook at the wheel centres, evaluated at the start of each output sample
    and held over it (explicit coupling; tyre modes ≪ 1/h). A compiled tyre model runs the same
    scheme without a Python call per sample: :meth:`road_kernel` hands it the kernel's
    arguments and record arrays, it calls :func:`wheel_state` and :func:`road_sample` per
    sample, and :meth:`finish_road` books the block (guard, counters, quasi-static modes) --
    the proving ground does this, with numbers bit-identical to ``step_road``.

    Divergence guard (:mod:`.guard`): checked after every block, before anything is
    returned; a failure raises :class:`SimulationDivergence` naming block, sample and dof /
    row / channel (``step_block``: also non-finite sensor outputs), and the simulator refuses
    to step again until :meth:`reset` / :meth:`set_state`.
    """

    def __init__(self, assembly: Assembly, config: IntegratorConfig | None = None,
                 sensors: SensorSet | None = None, static: StaticSolution | None = None,
                 mode: str = "rig") -> None:
        if mode not in ("rig", "road"):
            raise IntegratorError(f"mode must be 'rig' or 'road', got {mode!r}")
        self.config = config or IntegratorConfig()
        self.static = static if static is not None else static_equilibrium(assembly)
        a = self.static.assembly
        if mode == "road":
            a = a.without_rods()
        self.assembly = a
        self.mode = mode
        self.sensors = sensors
        self._force_inputs: tuple[str, ...] = ()
        self._force_loop: ForceActuators | None = None
        self._rig_assembly = self.assembly
        self._precompute()
        if sensors is not None and self._qs.size:
            self.sensors = sensors.with_zero_rates(self._qs)
        self.reset()

    # ----------------------------------------------------------------- set-up
    def _precompute(self) -> None:
        a, cfg = self.assembly, self.config
        h = 1.0 / (cfg.sample_rate * cfg.substeps)
        al = cfg.alpha
        beta = 0.25 * (1.0 - al) ** 2
        gamma = 0.5 - al
        body = a.body
        omega = 2.0 * np.pi * np.asarray(body.frequencies_hz, dtype=float)
        qs = np.zeros(a.n_dof, dtype=bool)
        if cfg.quasi_static_above_hz is not None:
            qs[body.n_rigid:a.n_q] = omega[body.n_rigid:] >= 2.0 * np.pi * cfg.quasi_static_above_hz
        self._dyn = np.flatnonzero(~qs)
        self._qs = np.flatnonzero(qs)
        dyn, qsi = self._dyn, self._qs
        Bfull = a.B.toarray()
        Bd = Bfull[:, dyn]
        Bs = Bfull[:, qsi]
        sd = (a.mass + (1.0 + al) * (gamma * h * a.damping + beta * h * h * a.stiffness))[dyn]
        self._sinv = 1.0 / sd
        W = (Bd * self._sinv) @ Bd.T
        bp = (1.0 + al) * beta * h * h
        w2s = a.stiffness[qsi]
        Ws = (Bs / w2s) @ Bs.T / bp if qsi.size else np.zeros((0, 0))
        sg = Bs @ (a.gravity_force[qsi] / w2s) if qsi.size else np.zeros(a.n_rows)
        Wtot = W + Ws if qsi.size else W
        kind = a.laws.kind
        lin = a.laws.is_linear()
        li = np.flatnonzero(lin)
        ni = np.flatnonzero(~lin)
        par = a.laws.par
        kL, cL, f0L = par[li, 0].copy(), par[li, 1].copy(), par[li, 2].copy()
        KL = (1.0 + al) * (beta * h * h * kL + gamma * h * cL)
        A = np.linalg.inv(np.eye(li.size) + KL[:, None] * Wtot[np.ix_(li, li)])
        P = Wtot[np.ix_(ni, li)] @ A
        Q = A @ (KL[:, None] * Wtot[np.ix_(li, ni)])
        Wt = Wtot[np.ix_(ni, ni)] - Wtot[np.ix_(ni, li)] @ Q
        c = np.ascontiguousarray
        mass = a.mass[dyn]
        # rows touching only rigid parts (actuator rods, track rod) use the part columns only
        c0 = int(np.sum(dyn < a.n_q))
        part_only = ~np.any(Bd[:, :c0] != 0.0, axis=1)
        rows_m, rows_p = np.flatnonzero(~part_only), np.flatnonzero(part_only)
        Bp = Bd[np.ix_(rows_p, np.arange(c0, dyn.size))]
        self._ops = Operators(
            fg=c(a.gravity_force[dyn]), dc=c(a.damping[dyn]), dk=c(a.stiffness[dyn]),
            sinv=c(self._sinv), W=c(W), li=c(li.astype(np.int64)),
            ni=c(ni.astype(np.int64)), kL=c(kL), cL=c(cL), f0L=c(f0L),
            inpL=c(a.input_index[li].astype(np.int64)), A=c(A), P=c(P), Q=c(Q), Wt=c(Wt),
            kindN=c(kind[ni].astype(np.int64)), parN=c(par[ni]), tx=c(a.laws.tab_x),
            ty=c(a.laws.tab_y), tm=c(a.laws.tab_m), WM=c((Bd / mass) @ Bd.T),
            MinvBT=c(Bd.T / mass[:, None]), Ws=c(Ws), sg=c(sg),
            rows_m=c(rows_m.astype(np.int64)), rows_p=c(rows_p.astype(np.int64)),
            Bm=c(Bd[rows_m]), BmT=c(Bd[rows_m].T), Bp=c(Bp), BpT=c(Bp.T))
        self._W = W
        self._Bd = Bd
        self._Bs = Bs
        self._w2s = w2s
        wheel_ops = np.stack([a.wheel_operator(w.name) for w in a.wheels]) \
            if a.wheels else np.zeros((0, 3, a.n_dof))
        self._wheel_ops = wheel_ops
        self._wheel_ops_dyn = c(wheel_ops[:, :, dyn])
        self._steer_dof = np.array([a.part_dofs(w.part).start + 5 if w.steered else -1
                                    for w in a.wheels], dtype=np.int64)
        pos_in_dyn = {int(j): i for i, j in enumerate(dyn)}
        self._steer_dyn = np.array([pos_in_dyn[int(i)] if i >= 0 else -1
                                    for i in self._steer_dof], dtype=np.int64)

    @property
    def n_quasi_static(self) -> int:
        """Body modes above ``quasi_static_above_hz`` handled quasi-statically."""
        return int(self._qs.size)

    def reset(self) -> None:
        """Back to the static equilibrium at t = 0 with zero input."""
        self.newton_failures = 0
        self.newton_iterations = 0
        self.n_samples = 0
        self.n_blocks = 0
        f_ext: np.ndarray | None = None
        if self.mode == "road":
            # the tyres carry the static wheel loads the rods carried
            loads = dict(self.static.wheel_loads)
            f_ext = sum((self._wheel_ops[i].T @ loads[w.name]
                         for i, w in enumerate(self.assembly.wheels)),
                        np.zeros(self.assembly.n_dof))
        self.set_state(self.static.z, np.zeros(self.assembly.n_dof), f_ext=f_ext)
        if self._force_loop is not None:
            self._force_loop.reset()

    # ------------------------------------------------------------ force control
    @property
    def force_inputs(self) -> tuple[str, ...]:
        """Inputs under force control (their input columns are force commands [N])."""
        return self._force_inputs

    def set_force_control(self, inputs: tuple[str, ...], loop: ForceActuators | None) -> None:
        """Force-control ``inputs`` (names of ``assembly.input_names``; ``()`` / None for pure
        displacement input) through ``loop`` and reset to the static state (module
        docstring)."""
        if self.mode != "rig":
            raise IntegratorError("set_force_control needs rig mode")
        inputs = tuple(inputs)
        base = self._rig_assembly
        names = tuple(base.input_names)
        unknown = [i for i in inputs if i not in names]
        if unknown:
            raise IntegratorError(f"set_force_control: unknown inputs {unknown}; inputs "
                                  f"{list(names)}")
        if inputs and loop is None:
            raise IntegratorError("set_force_control: force inputs need a loop")
        cols = np.array([names.index(i) for i in inputs], dtype=np.int64)
        rows = []
        for c, name in zip(cols, inputs, strict=True):
            r = np.flatnonzero(base.input_index == c)
            if r.size != 1:
                raise IntegratorError(f"set_force_control: input {name} has {r.size} rod rows "
                                      "(need exactly one)")
            rows.append(int(r[0]))
        rows_a = np.array(rows, dtype=np.int64)
        par = base.laws.par.copy()
        f0 = self.static.forces[rows_a].copy()
        par[rows_a, :3] = 0.0
        par[rows_a, 2] = f0  # the row keeps its static force; the actuator adds F_a
        self.assembly = base.with_laws(dataclasses.replace(base.laws, par=par)) if inputs \
            else base
        self._precompute()
        ops = []
        for c in cols:
            wheel, _, axis = names[c].partition("_")
            ops.append(self.assembly.wheel_operator(wheel)["xyz".index(axis)])
        self._force_ops = np.array(ops).reshape(len(ops), self.assembly.n_dof)
        self._force_inputs = inputs
        self._force_cols = cols
        self._force_rows = rows_a
        self._force_f0 = f0
        self._force_s0 = self.static.strokes[rows_a].copy()
        self._force_loop = loop if inputs else None
        self.reset()

    def set_state(self, z: np.ndarray, zd: np.ndarray, d: np.ndarray | None = None,
                  f_ext: np.ndarray | None = None) -> None:
        """Start from state (z, ż) with input d (default 0); z̈ from the equations of motion
        (quasi-static modes: their displacement enters through their element-space image)."""
        a = self.assembly
        nin = len(a.input_names)
        dd = np.zeros(nin) if d is None else np.asarray(d, dtype=float).copy()
        z = np.array(z, dtype=float)
        zd = np.array(zd, dtype=float)
        f, _, _ = a.row_forces(z, zd, dd, np.zeros(nin))
        acc = a.acceleration(z, zd, dd, np.zeros(nin), f_ext)
        dyn, qsi = self._dyn, self._qs
        self._x = z[dyn].copy()
        self._v = zd[dyn].copy()
        self._a = acc[dyn].copy()
        self._s = self._Bd @ self._x
        self._sd = self._Bd @ self._v
        self._sdd = self._Bd @ self._a
        self._ss = self._Bs @ z[qsi] if qsi.size else np.zeros(a.n_rows)
        self._ssd = self._Bs @ zd[qsi] if qsi.size else np.zeros(a.n_rows)
        self._ssdd = np.zeros(a.n_rows)
        self._F = f
        self._Fold = f.copy()
        self._WF = self._W @ f
        self._WFs = self._ops.Ws @ f if qsi.size else np.zeros(a.n_rows)
        self._dprev = dd
        self._ddprev = np.zeros(nin)
        self._guard = DivergenceGuard(self.config, a, self._dyn, self.static.z, z, zd, dd, f)

    @property
    def time(self) -> float:
        """Time of the last output sample [s] (0 = static state)."""
        return self.n_samples / self.config.sample_rate

    def _full(self, xd: np.ndarray, forces: np.ndarray, quasi_static: bool) -> np.ndarray:
        """Full-size (samples x n) array from the dynamic part; quasi-static modes from
        q_s = Ω_s⁻² (g_s − B_sᵀ F) (``quasi_static``) or 0 (their rates)."""
        out = np.zeros((xd.shape[0], self.assembly.n_dof))
        out[:, self._dyn] = xd
        if quasi_static and self._qs.size:
            g = self.assembly.gravity_force[self._qs]
            qs = np.empty((xd.shape[0], self._qs.size))
            rowwise_affine(np.ascontiguousarray(forces), np.ascontiguousarray(-self._Bs.T), g,
                           1.0 / self._w2s, qs)
            out[:, self._qs] = qs
        return out

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of (z, ż, z̈) now (quasi-static modes: displacement only)."""
        f = self._F[None, :]
        return (self._full(self._x[None, :], f, True)[0],
                self._full(self._v[None, :], f, False)[0],
                self._full(self._a[None, :], f, False)[0])

    # -------------------------------------------------------------- stepping
    def _advance(self, inputs: np.ndarray, fext: np.ndarray,
                 defer: list[tuple[np.ndarray, ...]] | None = None) -> RawBlock:
        """Integrate one block; the divergence guard checks it now, or (``defer``: a list)
        later over several calls (:meth:`_check_deferred`)."""
        if self._guard.diverged:
            raise SimulationDivergence(f"{self._guard.diverged} (reset the simulator first)")
        a = self.assembly
        ns = inputs.shape[0]
        nd = self._dyn.size
        rec_x = np.empty((ns, nd))
        rec_v = np.empty((ns, nd))
        rec_a = np.empty((ns, nd))
        rec_s = np.empty((ns, a.n_rows))
        rec_f = np.empty((ns, a.n_rows))
        fext = np.asarray(fext, dtype=np.float64)
        if self._qs.size and np.any(fext[:, self._qs] != 0.0):
            raise IntegratorError(QS_FORCE_ERROR)
        fext_d = np.ascontiguousarray(fext[:, self._dyn])
        inputs = np.array(inputs, dtype=np.float64)
        loop = self._force_loop
        if loop is not None:
            cols = self._force_cols
            fa = np.asarray(loop.force(inputs[:, cols]), dtype=np.float64)
            fext = fext + fa @ self._force_ops
            if self._qs.size and np.any(fext[:, self._qs] != 0.0):
                raise IntegratorError("force actuators act on quasi-static body modes")
            fext_d = np.ascontiguousarray(fext[:, self._dyn])
            inputs[:, cols] = 0.0
        nf = np.zeros(ns, dtype=np.int64)
        nrow = np.full(ns, -1, dtype=np.int64)
        fails, iters = self._kernel(inputs, fext_d, rec_x, rec_v, rec_a, rec_s, rec_f, nf, nrow)
        if loop is not None:
            rows = self._force_rows
            rec_f[:, rows] = self._force_f0 - fa
            inputs[:, cols] = rec_s[:, rows] - self._force_s0
        if defer is None:
            self._guard.check(rec_x, rec_v, rec_a, rec_s, rec_f, inputs, fext_d, nf, nrow,
                              self.n_samples, self.n_blocks)
        else:
            defer.append((rec_x, rec_v, rec_a, rec_s, rec_f, inputs, fext_d, nf, nrow))
        if loop is not None:
            loop.observe(inputs[:, cols])
        self.newton_failures += int(fails)
        self.newton_iterations += int(iters)
        self.n_samples += ns
        return RawBlock(self._full(rec_x, rec_f, True), self._full(rec_v, rec_f, False),
                        self._full(rec_a, rec_f, False), rec_s, rec_f, inputs)

    def _kernel_args(self) -> tuple[HHTSettings, Operators, HHTState]:
        """The arguments of :func:`hht_block` between ``fext`` and the record: the scheme's
        settings, the precomputed operators and the state arrays (updated in place)."""
        cfg = self.config
        return (HHTSettings(cfg.substeps, cfg.sample_rate, cfg.alpha, cfg.newton_tol,
                            cfg.newton_max_iter), self._ops,
                HHTState(self._x, self._v, self._a, self._s, self._sd, self._sdd, self._F,
                         self._Fold, self._WF, self._dprev, self._ddprev, self._ss, self._ssd,
                         self._ssdd, self._WFs))

    def _kernel(self, inputs: np.ndarray, fext_d: np.ndarray, rec_x: np.ndarray,
                rec_v: np.ndarray, rec_a: np.ndarray, rec_s: np.ndarray,
                rec_f: np.ndarray, rec_nf: np.ndarray, rec_nrow: np.ndarray) -> tuple[int, int]:
        return hht_block(np.ascontiguousarray(inputs, dtype=np.float64), fext_d,
                         *self._kernel_args(),
                         BlockRecord(rec_x, rec_v, rec_a, rec_s, rec_f, rec_nf, rec_nrow))

    def _check_deferred(self, defer: list[tuple[np.ndarray, ...]]) -> None:
        """Divergence guard over the blocks collected by :meth:`_advance` (``defer``)."""
        if defer:
            x, v, a, s, f, u, fe, nf, nrow = (np.concatenate([b[i] for b in defer])
                                              for i in range(len(defer[0])))
            self._guard.check(x, v, a, s, f, u, fe, nf, nrow, self.n_samples - x.shape[0],
                              self.n_blocks)

    def step_raw(self, spindle_motion: np.ndarray) -> RawBlock:
        """Advance by ``len(spindle_motion)`` samples (rig mode); recorded states."""
        raw = self._step_rig(spindle_motion)
        self.n_blocks += 1
        return raw

    def _step_rig(self, spindle_motion: np.ndarray) -> RawBlock:
        d = np.asarray(spindle_motion, dtype=float)
        nin = len(self.assembly.input_names)
        if d.ndim != 2 or d.shape[1] != nin:
            raise IntegratorError(
                f"spindle_motion: expected (samples x {nin}) for inputs "
                f"{list(self.assembly.input_names)}, got shape {d.shape}")
        if not np.all(np.isfinite(d)):
            bad = np.argwhere(~np.isfinite(d))[0]
            raise IntegratorError(f"spindle_motion: contains NaN/inf (first: row {bad[0]}, "
                                  f"input {self.assembly.input_names[bad[1]]})")
        return self._advance(d, np.zeros((1, self.assembly.n_dof)))

    def step_block(self, spindle_motion: np.ndarray) -> np.ndarray:
        """Advance one block in rig mode and return the sensor outputs (samples x channels)."""
        if self.sensors is None:
            raise IntegratorError("step_block needs a SensorSet (sensors=...); use step_raw")
        raw = self._step_rig(spindle_motion)
        y = np.asarray(self.sensors.evaluate(raw))
        bad = ~np.isfinite(y)
        if bad.any():
            k, c = (int(i) for i in np.argwhere(bad)[0])
            raise self._guard.diverge(k, f"non-finite sensor output ({y[k, c]}) on channel "
                                      f"{self.sensors.names[c]}",
                                      self.n_samples - y.shape[0], self.n_blocks)
        self.n_blocks += 1
        return y

    def wheel_states(self) -> WheelStates:
        """Current wheel-centre states (road hook input)."""
        nw = len(self.assembly.wheels)
        pos, vel, steer = np.empty((nw, 3)), np.empty((nw, 3)), np.empty(nw)
        wheel_state(self._x, self._v, self._wheel_ops_dyn, self._steer_dyn, pos, vel, steer)
        return WheelStates(tuple(w.name for w in self.assembly.wheels), pos, vel, steer)

    def road_kernel(self, n_samples: int) -> RoadKernel:
        """What a compiled road loop (:func:`road_sample`) needs to advance ``n_samples``
        output samples: the wheel operators, the kernel arguments (state updated in place) and
        empty record arrays. Hand it back to :meth:`finish_road` with the number of samples
        done (the tyre model stays with the caller: this module knows no tyres)."""
        nin = len(self.assembly.input_names)
        if self.mode != "road" and nin:
            raise IntegratorError("step_road needs mode='road' (rods removed)")
        if self._guard.diverged:
            raise SimulationDivergence(f"{self._guard.diverged} (reset the simulator first)")
        if self._qs.size and np.any(self._wheel_ops[:, :, self._qs] != 0.0):
            raise IntegratorError(QS_FORCE_ERROR)
        if self._force_loop is not None:
            raise IntegratorError("force actuators are a rig-mode feature (road mode has no "
                                  "rods)")
        ns, nd, m = int(n_samples), self._dyn.size, self.assembly.n_rows
        rec = RoadRecord(np.empty((ns, nd)), np.empty((ns, nd)), np.empty((ns, nd)),
                         np.empty((ns, m)), np.empty((ns, m)), np.zeros(ns, dtype=np.int64),
                         np.full(ns, -1, dtype=np.int64), np.zeros((ns, nd)),
                         np.empty((ns, len(self.assembly.wheels), 3)))
        return RoadKernel(self._wheel_ops_dyn, self._steer_dyn, np.zeros((1, nin)),
                          self._kernel_args(), rec, self.n_samples,
                          float(self.config.sample_rate), self._x, self._v)

    def finish_road(self, kernel: RoadKernel, done: int, fails: int, iters: int) -> RawBlock:
        """Book ``done`` samples advanced by a compiled road loop (:meth:`road_kernel`): the
        divergence guard over them (:mod:`.guard`), the counters, the recorded states with
        the quasi-static modes filled in."""
        r = kernel.record
        parts = tuple(a[:done] for a in r[:7])
        x, v, acc, s, f, nf, nrow = parts
        inputs = np.zeros((done, kernel.zero_inputs.shape[1]))
        self.newton_failures += int(fails)
        self.newton_iterations += int(iters)
        self.n_samples += done
        self._guard.check(x, v, acc, s, f, inputs, r.fext[:done], nf, nrow,
                          self.n_samples - done, self.n_blocks)
        self.n_blocks += 1
        return RawBlock(self._full(x, f, True), self._full(v, f, False),
                        self._full(acc, f, False), s, f, inputs, r.wheel_forces[:done])

    def step_road(self, n_samples: int, wheel_force_fn: WheelForceFn) -> RawBlock:
        """Advance ``n_samples`` in road mode with tyre forces from ``wheel_force_fn`` (the
        divergence guard checks the whole call at its end; the tyre hook is never called with
        a non-finite state)."""
        nin = len(self.assembly.input_names)
        if self.mode != "road" and nin:
            raise IntegratorError("step_road needs mode='road' (rods removed)")
        blocks = []
        fws = []
        zero_in = np.zeros((1, nin))
        defer: list[tuple[np.ndarray, ...]] = []
        for _ in range(int(n_samples)):
            t = (self.n_samples + 1) / self.config.sample_rate
            fw = np.asarray(wheel_force_fn(t, self.wheel_states()), dtype=float)
            if fw.shape != (len(self.assembly.wheels), 3):
                raise IntegratorError(f"wheel_force_fn returned shape {fw.shape}, expected "
                                      f"({len(self.assembly.wheels)}, 3)")
            fext = np.einsum("wkn,wk->n", self._wheel_ops, fw)[None, :]
            blocks.append(self._advance(zero_in, fext, defer))
            fws.append(fw)
            if not (np.isfinite(self._x).all() and np.isfinite(self._v).all()):
                break  # reported by the guard below
        self._check_deferred(defer)
        self.n_blocks += 1

        def cat(name: str) -> np.ndarray:
            return np.concatenate([getattr(b, name) for b in blocks])

        return RawBlock(cat("z"), cat("zd"), cat("zdd"), cat("s"), cat("forces"), cat("inputs"),
                        np.array(fws).reshape(-1, len(self.assembly.wheels), 3))
