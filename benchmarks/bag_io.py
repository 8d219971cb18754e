"""Bag write/read throughput: blocks of samples vs one message per sample (same run).

A 10-minute, 58-channel, 512 Hz recording (307 200 samples) is written and read back through
``coach_rig_ros.bags`` (ChannelBlock messages of 128 samples) and, as the baseline, as one
ChannelBlock message per sample (names repeated in every message, as a naive recorder would).
Prints samples/s for both and the ratio. Run: ``.venv/bin/python benchmarks/bag_io.py``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from coach_rig_ros.bags import MEASURED_TOPIC, read_bag, write_bag
from coach_rig_ros.sample_data import random_channels


def _timed(fn, *args, **kw):
    t = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--block-size", type=int, default=128)
    a = ap.parse_args()
    th = random_channels(a.minutes * 60.0, 512.0, seed=0)
    n = th.n_samples
    with tempfile.TemporaryDirectory() as d:
        rows = []
        for label, bs in (("one message per sample (baseline)", 1),
                          (f"blocks of {a.block_size} samples", a.block_size)):
            bag = Path(d) / f"b{bs}"
            _, tw = _timed(write_bag, bag, {MEASURED_TOPIC: th}, block_size=bs)
            back, tr = _timed(read_bag, bag)
            assert np.array_equal(back.data, th.data)
            size = sum(f.stat().st_size for f in bag.iterdir()) / 1e6
            rows.append((label, tw, tr, size))
            print(f"{label:36s} write {n / tw:12,.0f} samples/s ({tw:6.2f} s)  "
                  f"read {n / tr:12,.0f} samples/s ({tr:6.2f} s)  {size:7.1f} MB", flush=True)
    (_, bw, br, _), (_, kw_, kr, _) = rows
    print(f"{len(th.names)} channels x {n} samples at 512 Hz ({a.minutes:g} min): blocks are "
          f"{bw / kw_:.0f}x faster to write and {br / kr:.0f}x faster to read than one "
          "message per sample")


if __name__ == "__main__":
    main()
