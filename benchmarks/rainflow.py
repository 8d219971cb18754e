"""Benchmark: rainflow cycles + pseudo-damage of a 10 M-sample signal vs fatpack and rainflow.

Signal: white Gaussian noise low-passed at 45 Hz (4th-order Butterworth, fs = 512 Hz), the
evaluation band of the correlation. Damage: Basquin beta = 6, no knee, S = range, residue
counted as half cycles (ASTM E1049-85 5.4.4).

Contenders, all in this run, each after a warm-up call:

* ours, fused: ``coach_rig_ros.signals.rainflow.pseudo_damage`` (no cycle arrays).
* ours, cycles: ``rainflow()`` (all ranges/means/counts materialised) + ``miner_sum``.
* ``rainflow`` package 3.x: ``extract_cycles`` (pure Python ASTM 5.4.4), ``sum n * S**6``.
* ``fatpack`` 0.7: ``find_rainflow_ranges(y, k)`` -- its own pipeline, which snaps the signal to
  ``k`` load classes and closes the residue by repetition, so its damage differs by design; and
  "fatpack exact": its 4-point kernel ``find_rainflow_cycles`` on exact turning points with the
  residue counted as half cycles, which must agree with ours to 1e-9.

Usage: ``python benchmarks/rainflow.py [--samples N] [--repeat R] [--white]``.
Exits non-zero when a damage disagrees by more than 1e-9 relative.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy.signal as ss

# this file is named like the ``rainflow`` package: drop its folder from the import path
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent))

from coach_rig_ros.signals.damage import miner_sum  # noqa: E402
from coach_rig_ros.signals.rainflow import pseudo_damage, rainflow, turning_points  # noqa: E402

BETA = 6.0


def _best(fn: Callable[[], float], repeat: int) -> tuple[float, float]:
    best = np.inf
    val = np.nan
    for _ in range(repeat):
        t0 = time.perf_counter()
        val = fn()
        best = min(best, time.perf_counter() - t0)
    return best, val


def ours_fused(x: np.ndarray) -> float:
    return pseudo_damage(x)


def ours_cycles(x: np.ndarray) -> float:
    c = rainflow(x)
    return miner_sum(c.ranges, c.counts)


def rainflow_pkg(x: np.ndarray) -> float:
    import rainflow as rfp

    d = 0.0
    for rng, _mean, count, _i, _j in rfp.extract_cycles(x):
        d += count * rng ** BETA
    return d


def fatpack_own(x: np.ndarray, k: int = 256) -> float:
    import fatpack

    s = fatpack.find_rainflow_ranges(x, k=k)
    return float(np.sum(s ** BETA))


def fatpack_exact(x: np.ndarray) -> float:
    import fatpack

    cyc, res = fatpack.find_rainflow_cycles(turning_points(x))
    full = np.abs(cyc[:, 1] - cyc[:, 0]) if cyc.ndim == 2 else np.empty(0)
    half = np.abs(np.diff(res))
    return float(np.sum(full ** BETA) + 0.5 * np.sum(half ** BETA))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=10_000_000)
    ap.add_argument("--repeat", type=int, default=3, help="best of R runs for our code")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--white", action="store_true",
                    help="unfiltered white noise (2/3 of the samples are turning points)")
    args = ap.parse_args()

    rng = np.random.default_rng(args.seed)
    x = rng.standard_normal(args.samples)
    if not args.white:
        x = ss.sosfilt(ss.butter(4, 45.0, fs=512.0, output="sos"), x)
    n_tp = turning_points(x).size
    print(f"signal: {args.samples} samples, {n_tp} turning points")

    warm = x[:10_000]
    for fn in (ours_fused, ours_cycles, rainflow_pkg, fatpack_own, fatpack_exact):
        fn(warm)  # numba compile / cache load, imports

    rows: list[tuple[str, float, float]] = []
    rows.append(("ours fused pseudo_damage", *_best(lambda: ours_fused(x), args.repeat)))
    rows.append(("ours rainflow()+miner_sum", *_best(lambda: ours_cycles(x), args.repeat)))
    rows.append(("rainflow pkg extract_cycles", *_best(lambda: rainflow_pkg(x), 1)))
    rows.append(("fatpack find_rainflow_ranges k=256", *_best(lambda: fatpack_own(x), 1)))
    rows.append(("fatpack exact 4-point + half residue", *_best(lambda: fatpack_exact(x), 1)))

    ref_t, ref_d = rows[0][1], rows[0][2]
    ok = True
    print(f"{'contender':40s} {'time [s]':>9s} {'ratio':>8s} {'damage':>14s} {'rel.diff':>9s}")
    for name, t, d in rows:
        rel = abs(d - ref_d) / ref_d
        exact = not name.startswith("fatpack find")
        flag = ""
        if exact and rel > 1e-9:
            ok = False
            flag = "  MISMATCH"
        elif not exact:
            flag = "  (quantised to k classes, repeated residue: not comparable)"
        print(f"{name:40s} {t:9.3f} {t / ref_t:7.1f}x {d:14.6e} {rel:9.1e}{flag}")
    peers = [t for name, t, _ in rows[2:]]
    print(f"best peer / ours fused = {min(peers) / ref_t:.1f}x; ours fused = {ref_t:.3f} s "
          f"(goal <= 0.2 s)")
    print("damage agreement to 1e-9:", "OK" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
