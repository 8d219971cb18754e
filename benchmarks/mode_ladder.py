"""Benchmark: the mode ladder -- every kept-mode count cut from one Craig-Bampton reduction.

Body: the default body-in-white (``config/body.yaml`` at its own mesh) with the accelerometer
points, as the simulator builds it. For each count ``n`` of ``--counts``:

* baseline (same run): a direct reduction per count, ``build_flex_body(n, use_cache=False)``
  (sparse LU + shift-invert Lanczos + projection + orthonormalisation);
* ladder: one reduction at the largest count ``N`` into a fresh cache directory (the
  :class:`~coach_rig_ros.structure.craig_bampton.CBLadder` file), then every ``n < N`` cut
  from it by ``build_flex_body`` (reads the ladder file, orthonormalises the leading block).

Printed: the time per count (goal: a cut < 1 s), the ratio of the baseline's total to the
ladder's (one reduction + the cuts), and the agreement of each cut body with the direct one:
largest relative difference of the elastic frequencies, of the point modes per mode (sign
aligned, relative to the mode's largest entry) and the relative gap of the fixed-interface
frequencies at the cut. Exits non-zero when a frequency differs by more than 1e-8 relative.

Run: ``python benchmarks/mode_ladder.py [--counts 100,170,340] [--element-length L]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from coach_rig_ros.simulation import accelerometer_points
from coach_rig_ros.structure.bodyinwhite import build_body, load_body_config
from coach_rig_ros.structure.craig_bampton import (
    CBOptions,
    FlexBuild,
    build_flex_body,
)

FREQ_TOL = 1e-8


def _timed(fn: object, *args: object, **kwargs: object) -> tuple[FlexBuild, float]:
    t0 = time.perf_counter()
    fb = fn(*args, **kwargs)  # type: ignore[operator]
    return fb, time.perf_counter() - t0


def _shape_error(a: np.ndarray, b: np.ndarray) -> float:
    """Largest per-mode difference of point modes after sign alignment, relative to the mode's
    largest entry."""
    a2, b2 = a.reshape(-1, a.shape[-1]), b.reshape(-1, b.shape[-1])
    a2 = a2 * np.where(np.einsum("pq,pq->q", a2, b2) < 0, -1.0, 1.0)
    return float((np.abs(a2 - b2).max(axis=0) / np.abs(b2).max(axis=0)).max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", default="100,170,340",
                    help="fixed-interface mode counts, comma separated (the largest is N)")
    ap.add_argument("--element-length", type=float, default=None,
                    help="mesh size override [m] (default: the config's)")
    a = ap.parse_args()
    counts = sorted({int(c) for c in a.counts.split(",")})
    top = counts[-1]
    over = {} if a.element_length is None else {"element_length": a.element_length}
    model = build_body(load_body_config(**over))
    sensors = accelerometer_points()
    print(f"body: {model.n_dof} FE dof, {len(model.point_names)} interface points "
          f"({6 * len(model.point_names)} boundary dof), {len(sensors)} sensor points, "
          f"counts {counts}")

    direct: dict[int, tuple[FlexBuild, float]] = {}
    for n in counts:
        direct[n] = _timed(build_flex_body, model, CBOptions(n_modes=n), sensors,
                           use_cache=False)
        print(f"  direct reduction, {n:4d} modes: {direct[n][1]:7.2f} s")

    with tempfile.TemporaryDirectory(prefix="mode-ladder-") as cache:
        ladder: dict[int, tuple[FlexBuild, float]] = {}
        ladder[top] = _timed(build_flex_body, model, CBOptions(n_modes=top), sensors,
                             cache_dir=cache)
        print(f"  ladder: one reduction, {top:4d} modes: {ladder[top][1]:7.2f} s")
        for n in counts[:-1]:
            ladder[n] = _timed(build_flex_body, model, CBOptions(n_modes=n), sensors,
                               cache_dir=cache)
            fb = ladder[n][0]
            assert fb.truncated_from == top and not fb.solved, (n, fb.truncated_from)
            print(f"  ladder: {n:4d} modes cut from {top}: {ladder[n][1]:7.3f} s")

    worst_f = 0.0
    print(f"  {'modes':>5} {'direct [s]':>10} {'cut [s]':>8} {'ratio':>7} {'max |df|/f':>11} "
          f"{'shapes':>9} {'gap at cut':>10}")
    fixed = ladder[top][0].fixed_interface_hz
    for n in counts[:-1]:
        d, c = direct[n][0].flex, ladder[n][0].flex
        df = float(np.abs(c.frequencies_hz[c.n_rigid:] / d.frequencies_hz[d.n_rigid:] - 1).max())
        worst_f = max(worst_f, df)
        gap = (fixed[n] - fixed[n - 1]) / fixed[n]
        print(f"  {n:5d} {direct[n][1]:10.2f} {ladder[n][1]:8.3f} "
              f"{direct[n][1] / ladder[n][1]:6.0f}x {df:11.1e} "
              f"{_shape_error(c.point_modes, d.point_modes):9.1e} {gap:10.1e}")
    t_direct = sum(t for _, t in direct.values())
    t_ladder = sum(t for _, t in ladder.values())
    t_cut = max(ladder[n][1] for n in counts[:-1]) if len(counts) > 1 else 0.0
    print(f"  total: direct per count {t_direct:.1f} s, ladder {t_ladder:.1f} s "
          f"(one reduction + {len(counts) - 1} cuts): ratio {t_direct / t_ladder:.1f}x")
    print(f"  slowest cut {t_cut:.3f} s (goal < 1 s: {'met' if t_cut < 1.0 else 'NOT met'}); "
          f"largest frequency difference {worst_f:.1e} (tolerance {FREQ_TOL:.0e})")
    if worst_f > FREQ_TOL:
        sys.exit(1)


if __name__ == "__main__":
    main()
