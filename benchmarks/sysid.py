"""Benchmark: MIMO system identification (H1), 32 responses x 10 drives, 60 s at 1024 Hz.

Baseline (measured in the same run): the naive approach, one ``scipy.signal.csd`` call per
channel pair (10 x 10 drive pairs + 32 x 10 response/drive pairs, every call re-segmenting and
re-transforming both signals), then ``H = Syu Suu^-1`` per line. Ours:
:func:`coach_rig_ros.iteration.frf.estimate_frf` — one real FFT per channel per segment and
batched matrix products over the frequency lines. Both use Hann windows, 1024-sample segments,
50 % overlap and mean removal; the two H are checked to agree.

Goal (README performance table): <= 0.1 s (naive about 1.7 s). Run: ``python benchmarks/sysid.py``.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np
import scipy.signal

from coach_rig_ros.iteration.frf import WelchConfig, estimate_frf
from coach_rig_ros.iteration.noise import NoiseConfig, noise_drive

FS = 1024.0
DURATION = 60.0
N_DRIVES = 10
N_RESP = 32
NPERSEG = 1024


def make_data(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Pink noise drives and the responses of a random 10 -> 32 MIMO system plus sensor noise.

    Each response is a sum over drives of a random second-order resonance (2-40 Hz, 3-10 %
    damping) scaled by a random gain, filtered with ``lfilter`` — generated once, not timed.
    """
    rng = np.random.default_rng(seed)
    u = noise_drive(NoiseConfig(duration=DURATION, band=(0.5, 100.0), spectrum="pink",
                                rms=(1.0,), seed=seed, fade=1.0), N_DRIVES, FS)
    y = np.zeros((u.shape[0], N_RESP))
    modes = []
    for _ in range(6):
        f = rng.uniform(2.0, 40.0)
        z = rng.uniform(0.03, 0.1)
        b, a = scipy.signal.bilinear([(2 * np.pi * f) ** 2],
                                     [1.0, 2 * z * 2 * np.pi * f, (2 * np.pi * f) ** 2], FS)
        modes.append((b, a))
    modal_in = u @ rng.normal(size=(N_DRIVES, len(modes)))
    q = np.column_stack([scipy.signal.lfilter(b, a, modal_in[:, k])
                         for k, (b, a) in enumerate(modes)])
    y = q @ rng.normal(size=(len(modes), N_RESP)) + u @ (0.1 * rng.normal(size=(N_DRIVES, N_RESP)))
    y += 0.05 * y.std(axis=0) * rng.standard_normal(y.shape)
    return u, y


def naive_h1(u: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Per-pair ``scipy.signal.csd`` then a per-line solve: the baseline."""
    m, n = u.shape[1], y.shape[1]
    kw = {"fs": FS, "nperseg": NPERSEG, "noverlap": NPERSEG // 2, "window": "hann"}
    nf = NPERSEG // 2 + 1
    suu = np.empty((nf, m, m), dtype=complex)
    syu = np.empty((nf, n, m), dtype=complex)
    for i in range(m):
        for j in range(m):
            suu[:, i, j] = scipy.signal.csd(u[:, j], u[:, i], **kw)[1]
    for r in range(n):
        for d in range(m):
            syu[:, r, d] = scipy.signal.csd(u[:, d], y[:, r], **kw)[1]
    return np.linalg.solve(suu.transpose(0, 2, 1), syu.transpose(0, 2, 1)).transpose(0, 2, 1)


def best_of(fn: Callable[[], np.ndarray], repeats: int) -> tuple[float, float, np.ndarray]:
    """Best wall time and best CPU time (``process_time``, all threads) of ``repeats`` runs.

    On a shared, loaded machine the wall time includes waiting for a core; the CPU time of
    this process is the load-independent figure (>= the wall time of an unloaded single-core
    run, since BLAS threads are summed).
    """
    walls, cpus, out = [], [], np.empty(0)
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return min(walls), min(cpus), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats (best is shown)")
    args = parser.parse_args()
    u, y = make_data()
    welch = WelchConfig(nperseg=NPERSEG, overlap=0.5, window="hann", detrend="constant")
    print(f"system identification: {N_RESP} responses x {N_DRIVES} drives, "
          f"{DURATION:.0f} s at {FS:.0f} Hz, nperseg {NPERSEG} (best of {args.repeats})")
    w_ours, c_ours, res = best_of(lambda: estimate_frf(u, y, FS, welch).H, args.repeats)
    w_naive, c_naive, h_naive = best_of(lambda: naive_h1(u, y), max(1, args.repeats // 2))
    freq = np.fft.rfftfreq(NPERSEG, 1.0 / FS)
    excited = (freq >= 1.0) & (freq <= 99.0)  # inside the noise band (outside: H = 0 vs. noise)
    rel = (np.linalg.norm(res[excited] - h_naive[excited], axis=(1, 2))
           / np.linalg.norm(h_naive[excited], axis=(1, 2)))
    print(f"  {'':42s} {'wall [s]':>9s} {'CPU [s]':>9s}")
    print(f"  {'naive per-pair scipy.signal.csd + solve':42s} {w_naive:9.4f} {c_naive:9.4f}")
    print(f"  {'batched H1 (one FFT per channel/segment)':42s} {w_ours:9.4f} {c_ours:9.4f}")
    print(f"  {'speed-up':42s} {w_naive / w_ours:8.1f}x {c_naive / c_ours:8.1f}x")
    print(f"  goal <= 0.1 s: wall {'met' if w_ours <= 0.1 else 'missed'}, "
          f"CPU {'met' if c_ours <= 0.1 else 'missed'} (load average {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} cores)")
    print(f"  max relative difference of H, 1-99 Hz: {rel.max():.2e}")
    if not rel.max() < 1e-8:
        raise SystemExit("batched and naive H1 disagree")


if __name__ == "__main__":
    main()
