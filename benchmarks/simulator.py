"""Benchmark: real-time factor of the coach simulator at 512 Hz on one core.

Simulator: the default coach (flex body + front suspension + rear axle + powertrain + 10
actuator rods, all nonlinear elements active) driven block by block (128 samples per block,
as the simulator node does) with band-limited spindle noise, all catalog sensor channels
computed. Baseline in the same run: ``scipy.signal.lsim`` of the *linearised* model about the
static equilibrium (first-order state space, 2 n states, inputs = spindle displacements and
velocities, outputs = the 36 body accelerations), as the README's performance table describes.

Body: the structure package's Craig-Bampton body (``config/body.yaml``, 170 fixed-interface
modes + constraint modes, cached on disk) when it can be built, and the synthetic 176-mode body
(6 rigid + 170 flexible modes, 5–31 Hz, coach points + accelerometer points) as a fixed
reference. Run: ``python benchmarks/simulator.py [--seconds 20] [--synthetic-only]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np
from scipy import signal

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from coach_rig_ros.channels import load_catalog
from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.vehicle.assembly import (
    build_coach,
    linearise,
    load_vehicle_config,
    required_body_mass_properties,
    static_equilibrium,
)
from coach_rig_ros.vehicle.integrator import IntegratorConfig, Simulator
from coach_rig_ros.vehicle.sensors import SensorSet
from coach_rig_ros.vehicle.synthetic_body import synthetic_flexbody

FS = 512.0
BLOCK = 128


def accel_points() -> dict[str, tuple[float, float, float]]:
    cat = load_catalog()
    pts: dict[str, tuple[float, float, float]] = {}
    for c in cat.select("acceleration"):
        pts.setdefault(c.name[:-1], tuple(c.location))
    return pts


def structure_body() -> FlexBody | None:
    try:
        from coach_rig_ros.structure.bodyinwhite import build_body, load_body_config
        from coach_rig_ros.structure.craig_bampton import CBOptions, flex_body
    except ImportError:
        return None
    t0 = time.perf_counter()
    body = flex_body(build_body(load_body_config()), CBOptions(), sensor_points=accel_points())
    print(f"structure body: {body.n_modes} modes, {len(body.point_names)} points, "
          f"{body.n_fe_dof} FE dof ({time.perf_counter() - t0:.1f} s incl. cache)")
    return body


def synthetic_body() -> FlexBody:
    cfg = load_vehicle_config()
    t = required_body_mass_properties(cfg)
    return synthetic_flexbody(mass=t.body_mass, cog=(t.body_cog_x, 0.0, 1.3), n_flex=170,
                              frequencies_hz=np.linspace(5.0, 31.0, 170))


def spindle_noise(n: int, inputs: tuple[str, ...], seed: int = 1) -> np.ndarray:
    """Road-like spindle motion: displacement PSD ∝ 1/f² (white velocity, as ISO 8608 roads
    at constant speed) band-limited to 0.5–30 Hz; 4 mm rms vertical, 1 mm rms horizontal."""
    rng = np.random.default_rng(seed)
    sos = signal.butter(2, (0.5, 30.0), btype="bandpass", fs=FS, output="sos")
    v = signal.sosfilt(sos, rng.standard_normal((n + 2048, len(inputs))), axis=0)
    d = np.cumsum(v, axis=0) / FS
    d = signal.sosfilt(signal.butter(2, 0.5, btype="highpass", fs=FS, output="sos"), d,
                       axis=0)[2048:]
    amp = np.array([0.004 if i.endswith("_z") else 0.001 for i in inputs])
    return d * amp / np.std(d, axis=0)


def run_simulator(body: FlexBody, seconds: float) -> tuple[float, float, np.ndarray, object]:
    cfg = load_vehicle_config()
    a = build_coach(body, cfg)
    st = static_equilibrium(a)
    sensors = SensorSet(st, load_catalog().channels)
    sim = Simulator(a, IntegratorConfig(sample_rate=FS), sensors=sensors, static=st)
    n = int(seconds * FS)
    d = spindle_noise(n, a.input_names)
    sim.step_block(d[:BLOCK])                      # JIT warm-up (cached on disk after once)
    best_wall, best_cpu, out = np.inf, np.inf, None
    for _ in range(3):
        sim.reset()
        w0, c0 = time.perf_counter(), time.process_time()
        outs = [sim.step_block(d[i:i + BLOCK]) for i in range(0, n, BLOCK)]
        best_wall = min(best_wall, time.perf_counter() - w0)
        best_cpu = min(best_cpu, time.process_time() - c0)
        out = np.concatenate(outs)
    print(f"  dof {a.n_dof}, element rows {a.n_rows}, substeps {sim.config.substeps}, "
          f"quasi-static modes {sim.n_quasi_static}, "
          f"Newton iterations/step {sim.newton_iterations / (n * sim.config.substeps):.2f}, "
          f"non-converged {sim.newton_failures}, channels {len(sensors.names)}")
    return seconds / best_wall, seconds / best_cpu, out, (st, sensors, d)


def run_lsim(st, sensors: SensorSet, d: np.ndarray, seconds: float) -> float:
    a = st.assembly
    lin = linearise(st)
    n = a.n_dof
    minv = 1.0 / np.diag(lin.M)
    Bd = a.B.toarray()
    rods = np.flatnonzero(a.input_index >= 0)
    k = a.laws.par[rods, 0]
    c = a.laws.par[rods, 1]
    # rod force on the assembly: -B_rᵀ (k (s - d) + c (ṡ - ḋ)); the k s, c ṡ parts are in K, C
    Bu = np.zeros((2 * n, 2 * len(a.input_names)))
    Bu[n:, a.input_index[rods]] = (minv[:, None] * Bd[rods].T) * k
    Bu[n:, len(a.input_names) + a.input_index[rods]] = (minv[:, None] * Bd[rods].T) * c
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -minv[:, None] * lin.K
    A[n:, n:] = -minv[:, None] * lin.C
    acc = [i for i, s in enumerate(sensors.specs) if s.quantity == "acceleration"]
    Cy = sensors.Ca[acc] @ A[n:]
    Dy = sensors.Ca[acc] @ Bu[n:]
    sys_ = signal.StateSpace(A, Bu, Cy, Dy)
    ns = int(seconds * FS)
    u = np.hstack([d[:ns], np.gradient(d[:ns], 1.0 / FS, axis=0)])
    t = np.arange(ns) / FS
    w0 = time.perf_counter()
    signal.lsim(sys_, u, t)
    return seconds / (time.perf_counter() - w0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated time [s]")
    ap.add_argument("--lsim-seconds", type=float, default=4.0, help="baseline duration [s]")
    ap.add_argument("--synthetic-only", action="store_true", help="skip the structure body")
    args = ap.parse_args()
    bodies: list[tuple[str, FlexBody]] = [("synthetic 176-mode body", synthetic_body())]
    if not args.synthetic_only:
        sb = structure_body()
        if sb is not None:
            bodies.append(("structure CB body", sb))
    for label, body in bodies:
        print(f"{label}:")
        rt_wall, rt_cpu, out, (st, sensors, d) = run_simulator(body, args.seconds)
        assert np.all(np.isfinite(out))
        rt_lsim = run_lsim(st, sensors, d, args.lsim_seconds)
        print(f"  simulator (nonlinear, HHT-alpha, numba): {rt_wall:7.1f} x real time "
              f"(CPU time: {rt_cpu:.1f} x)")
        print(f"  baseline scipy.signal.lsim (linearised): {rt_lsim:7.1f} x real time")
        print(f"  ratio simulator / lsim: {rt_wall / rt_lsim:.1f}   goal >= 50 x real time: "
              f"{'met' if rt_wall >= 50.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
