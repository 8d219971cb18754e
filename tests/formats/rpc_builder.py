"""RPC III files built by hand from the spec, independent of the writer under test."""

from __future__ import annotations

import numpy as np


def rpc_record(key: str, value: str) -> bytes:
    return key.encode().ljust(32, b"\0") + value.encode().ljust(96, b"\0")


def build_rpc(params: list[tuple[str, str]], body: bytes, *, blocks: int | None = None) -> bytes:
    """Header records FORMAT/NUM_HEADER_BLOCKS/NUM_PARAMS + ``params``, then ``body``."""
    n_params = len(params) + 3
    blocks = blocks or -(-n_params // 4)
    head = [("FORMAT", "BINARY"), ("NUM_HEADER_BLOCKS", str(blocks)),
            ("NUM_PARAMS", str(n_params))]
    header = b"".join(rpc_record(k, v) for k, v in head + params)
    return header.ljust(blocks * 512, b"\0") + body


def int16_params(names: list[str], units: list[str], scales: list[float], dt: float,
                 ppf: int, ppg: int, frames: int) -> list[tuple[str, str]]:
    p = [("FILE_TYPE", "TIME_HISTORY"), ("DATA_TYPE", "SHORT_INTEGER"),
         ("CHANNELS", str(len(names))), ("DELTA_T", f"{dt:E}"), ("PTS_PER_FRAME", str(ppf)),
         ("PTS_PER_GROUP", str(ppg)), ("FRAMES", str(frames)), ("INT_FULL_SCALE", "32752")]
    for i, (n, u, s) in enumerate(zip(names, units, scales, strict=True), start=1):
        p += [(f"DESC.CHAN_{i}", n), (f"UNITS.CHAN_{i}", u), (f"SCALE.CHAN_{i}", f"{s:E}"),
              (f"UPPER_LIMIT.CHAN_{i}", "1.0"), (f"LOWER_LIMIT.CHAN_{i}", "-1.0")]
    return p


def demux_body(q: np.ndarray, ppg: int, *, pad_last_group: bool = True) -> bytes:
    """Channel-major groups written sample by sample (the layout in the MTS spec)."""
    n, n_ch = q.shape
    groups = -(-n // ppg)
    out = bytearray()
    for g in range(groups):
        pts = ppg if pad_last_group or g < groups - 1 else n - g * ppg
        for c in range(n_ch):
            for k in range(pts):
                idx = g * ppg + k
                v = int(q[min(idx, n - 1), c])
                out += int(v).to_bytes(2, "little", signed=True)
    return bytes(out)
