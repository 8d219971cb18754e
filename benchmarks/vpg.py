"""Benchmark: real-time factor of the virtual proving ground against the rig-mode simulator.

Same coach model (Craig-Bampton body of ``config/body.yaml``, or ``--element-length`` /
``--cb-modes``), same sample rate and block size, same run: first the rig-mode simulator
driven by road-like spindle motion (the baseline: what the rig/iteration loop costs), then the
proving ground (road mode, tyres with enveloping contact, tyre-state sub-steps, driver) over
the default track. Both compute every catalog channel. Prints both real-time factors and
their ratio VPG / rig.

Run: ``python benchmarks/vpg.py [--seconds 20] [--element-length 1.0 --cb-modes 60]``.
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

from coach_rig_ros.simulation import ModelSpec, build_simulator
from coach_rig_ros.vehicle.vpg import ProvingGround, VPGConfig, load_default_track

BLOCK = 128


def spindle_motion(n: int, inputs: tuple[str, ...], fs: float, seed: int = 1) -> np.ndarray:
    """1/f² displacement (white velocity) 0.5-30 Hz: 4 mm rms vertical, 1 mm horizontal."""
    rng = np.random.default_rng(seed)
    sos = signal.butter(2, (0.5, 30.0), btype="bandpass", fs=fs, output="sos")
    v = signal.sosfilt(sos, rng.standard_normal((n, len(inputs))), axis=0)
    d = np.cumsum(v, axis=0) / fs
    d = signal.sosfilt(signal.butter(2, 0.3, btype="highpass", fs=fs, output="sos"), d, axis=0)
    amp = np.array([4e-3 if i.endswith("_z") else 1e-3 for i in inputs])
    return d / np.std(d, axis=0) * amp * np.minimum(np.arange(n) / fs, 1.0)[:, None]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per run")
    ap.add_argument("--element-length", type=float, default=None)
    ap.add_argument("--cb-modes", type=int, default=170)
    a = ap.parse_args()
    spec = ModelSpec(element_length=a.element_length, cb_modes=a.cb_modes)
    t0 = time.perf_counter()
    rig = build_simulator(spec, mode="rig")
    road = build_simulator(spec, mode="road")
    track = load_default_track()
    print(f"model: {rig.assembly.body.n_modes} body modes ({rig.n_quasi_static} quasi-static), "
          f"{rig.assembly.n_dof} dof, {rig.assembly.n_rows} element rows; set-up "
          f"{time.perf_counter() - t0:.1f} s")
    fs = float(rig.config.sample_rate)
    n = round(a.seconds * fs)
    # warm-up (numba compile / caches) on both paths
    rig.step_block(np.zeros((BLOCK, len(rig.assembly.input_names))))
    ProvingGround(road, track, config=VPGConfig(settle_s=0.0)).run(0.5)

    u = spindle_motion(n, tuple(rig.assembly.input_names), fs)
    rig.reset()
    t0 = time.perf_counter()
    for i in range(0, n, BLOCK):
        rig.step_block(u[i:i + BLOCK])
    t_rig = time.perf_counter() - t0
    rtf_rig = a.seconds / t_rig

    vpg = ProvingGround(road, track, config=VPGConfig(settle_s=0.0))
    res = vpg.run(a.seconds, block_size=BLOCK)
    rtf_vpg = res.real_time_factor
    print(f"rig mode  (spindle motion, {len(u[0])} rods):   {a.seconds:.0f} s in {t_rig:6.2f} s "
          f"-> {rtf_rig:6.1f}x real time")
    print(f"VPG       (tyres + driver, {track.name}): {a.seconds:.0f} s in "
          f"{res.wall_time_s:6.2f} s -> {rtf_vpg:6.1f}x real time")
    print(f"ratio VPG / rig: {rtf_vpg / rtf_rig:.2f}")
    print(res.summary())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
