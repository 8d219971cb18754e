"""RPC III files built by hand from the spec, independent of the writer under test.

Layout (MTS RPC III): a header of 512-byte blocks of 128-byte records (32-byte keyword, 96-byte
value, ASCII, NUL padded; records 1-3 are FORMAT, NUM_HEADER_BLOCKS, NUM_PARAMS), then the data
in groups of PTS_PER_GROUP points per channel, channel after channel within a group. Samples are
16-bit two's complement integers (DATA_TYPE SHORT_INTEGER) or IEEE 754 single precision
(FLOATING_POINT), little endian for FORMAT BINARY / BINARY_IEEE_LITTLE_END and big endian for
BINARY_IEEE_BIG_END. Every sample is packed with :mod:`struct`, one at a time.
"""

from __future__ import annotations

import struct

import numpy as np

STRUCT_CODES = {
    ("BINARY", "SHORT_INTEGER"): "<h", ("BINARY_IEEE_LITTLE_END", "SHORT_INTEGER"): "<h",
    ("BINARY_IEEE_BIG_END", "SHORT_INTEGER"): ">h", ("BINARY", "FLOATING_POINT"): "<f",
    ("BINARY_IEEE_LITTLE_END", "FLOATING_POINT"): "<f",
    ("BINARY_IEEE_BIG_END", "FLOATING_POINT"): ">f",
}
"""struct code of one sample per (FORMAT, DATA_TYPE)."""


def rpc_record(key: str, value: str) -> bytes:
    return key.encode().ljust(32, b"\0") + value.encode().ljust(96, b"\0")


def build_rpc(params: list[tuple[str, str]], body: bytes, *, blocks: int | None = None,
              fmt: str = "BINARY") -> bytes:
    """Header records FORMAT/NUM_HEADER_BLOCKS/NUM_PARAMS + ``params``, then ``body``."""
    n_params = len(params) + 3
    blocks = blocks or -(-n_params // 4)
    head = [("FORMAT", fmt), ("NUM_HEADER_BLOCKS", str(blocks)),
            ("NUM_PARAMS", str(n_params))]
    header = b"".join(rpc_record(k, v) for k, v in head + params)
    return header.ljust(blocks * 512, b"\0") + body


def int16_params(names: list[str], units: list[str], scales: list[float], dt: float,
                 ppf: int, ppg: int, frames: int, *,
                 data_type: str = "SHORT_INTEGER") -> list[tuple[str, str]]:
    p = [("FILE_TYPE", "TIME_HISTORY"), ("DATA_TYPE", data_type),
         ("CHANNELS", str(len(names))), ("DELTA_T", f"{dt:E}"), ("PTS_PER_FRAME", str(ppf)),
         ("PTS_PER_GROUP", str(ppg)), ("FRAMES", str(frames)), ("INT_FULL_SCALE", "32752")]
    for i, (n, u, s) in enumerate(zip(names, units, scales, strict=True), start=1):
        p += [(f"DESC.CHAN_{i}", n), (f"UNITS.CHAN_{i}", u), (f"SCALE.CHAN_{i}", f"{s:E}"),
              (f"UPPER_LIMIT.CHAN_{i}", "1.0"), (f"LOWER_LIMIT.CHAN_{i}", "-1.0")]
    return p


def demux_body(q: np.ndarray, ppg: int, *, pad_last_group: bool = True,
               code: str = "<h") -> bytes:
    """Channel-major groups written sample by sample (the layout in the MTS spec).

    ``q``: samples x channels (integers for ``h`` codes, values for ``f``); the last group is
    padded by repeating each channel's last sample unless ``pad_last_group`` is false.
    """
    n, n_ch = q.shape
    groups = -(-n // ppg)
    out = bytearray()
    for g in range(groups):
        pts = ppg if pad_last_group or g < groups - 1 else n - g * ppg
        for c in range(n_ch):
            for k in range(pts):
                v = q[min(g * ppg + k, n - 1), c]
                out += struct.pack(code, int(v) if code.endswith("h") else float(v))
    return bytes(out)


def header_records(buf: bytes) -> list[tuple[str, str]]:
    """(keyword, value) of every non-empty header record, read by the spec's fixed layout."""
    n_blocks = int(buf[128 + 32:256].split(b"\0")[0])
    out = []
    for i in range(n_blocks * 4):
        rec = buf[i * 128:(i + 1) * 128]
        key = rec[:32].split(b"\0")[0].decode("latin-1")
        if key:
            out.append((key, rec[32:].split(b"\0")[0].decode("latin-1")))
    return out
