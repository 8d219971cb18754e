"""Fuzzing the RPC III reader: whatever the bytes, only Rpc3Error escapes."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coach_rig_ros.formats.rpc3 import Rpc3Error, decode_rpc3, encode_rpc3
from coach_rig_ros.timehistory import TimeHistory

from .rpc_builder import rpc_record

FUZZ = settings(max_examples=250, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _decode(buf: bytes) -> None:
    message = ""
    try:
        th = decode_rpc3(buf, "fuzz.rsp")
    except Rpc3Error as exc:
        message = str(exc)
    else:
        assert isinstance(th, TimeHistory)
        assert np.isfinite(th.data).all()
        return
    assert message.startswith("fuzz.rsp: ")


@FUZZ
@given(st.binary(max_size=3000))
def test_random_bytes(buf: bytes) -> None:
    _decode(buf)


_numbers = st.one_of(
    st.integers(-5, 5000).map(str),
    st.integers(-(10**30), 10**30).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["", " ", "1e400", "-0", "0x10", "1_0", "4.882812D-03", "²", "nan", "1.5"]),
    st.text(max_size=12),
)
_enum_values = {"FILE_TYPE": ["TIME_HISTORY", "MATRIX"],
                "DATA_TYPE": ["SHORT_INTEGER", "FLOATING_POINT", "X"],
                "FORMAT": ["BINARY", "BINARY_IEEE_LITTLE_END", "BINARY_IEEE_BIG_END", "ASCII"]}


@st.composite
def plausible_files(draw: st.DrawFn) -> bytes:
    """A mostly consistent header (random sizes, 1-3 channels) with a few corruptions."""
    n_ch = draw(st.integers(1, 3))
    ppf = draw(st.sampled_from([1, 2, 4, 16]))
    fpg = draw(st.sampled_from([1, 2, 4]))
    frames = draw(st.integers(0, 12))
    dtype = draw(st.sampled_from(["SHORT_INTEGER", "FLOATING_POINT"]))
    params = [("FILE_TYPE", "TIME_HISTORY"), ("DATA_TYPE", dtype), ("CHANNELS", str(n_ch)),
              ("DELTA_T", draw(st.sampled_from(["0.001953125", "4.882812E-03", "1"]))),
              ("PTS_PER_FRAME", str(ppf)), ("PTS_PER_GROUP", str(ppf * fpg)),
              ("FRAMES", str(frames)), ("INT_FULL_SCALE", "32752")]
    if draw(st.booleans()):
        params.append(("SAMPLES", str(draw(st.integers(0, frames * ppf + 2)))))
    for c in range(1, n_ch + 1):
        params += [(f"DESC.CHAN_{c}", draw(st.sampled_from([f"ch{c}", "", "CHAN_1", '"a b"']))),
                   (f"UNITS.CHAN_{c}", "g"),
                   (f"SCALE.CHAN_{c}", draw(st.sampled_from(["1E-3", "1e308", "2", "-1"]))),
                   (f"UPPER_LIMIT.CHAN_{c}", "1"), (f"LOWER_LIMIT.CHAN_{c}", "-1")]
    for _ in range(draw(st.integers(0, 3))):  # corruptions
        i = draw(st.integers(0, len(params) - 1))
        kind = draw(st.sampled_from(["drop", "value", "dup", "key"]))
        key, value = params[i]
        if kind == "drop":
            del params[i]
        elif kind == "value":
            choices = _enum_values.get(key)
            values = _numbers if choices is None else st.sampled_from(choices) | _numbers
            params[i] = (key, draw(values)[:90])
        elif kind == "dup":
            params.append(params[i])
        else:
            params[i] = (draw(st.sampled_from(["DESC.CHAN_9", "SCALE.CHAN_\u00b2", "", "X"])),
                         value)
    n_params = len(params) + 3
    blocks = draw(st.one_of(st.just(-(-n_params // 4)), st.integers(-1, 8)))
    declared = draw(st.one_of(st.just(n_params), st.just(n_params), st.integers(-2, 40)))
    fmt = draw(st.one_of(st.just("BINARY"), st.sampled_from(_enum_values["FORMAT"])))
    head = [("FORMAT", fmt), ("NUM_HEADER_BLOCKS", str(blocks)), ("NUM_PARAMS", str(declared))]
    header = b"".join(rpc_record(k, v) for k, v in head + params)
    header = header.ljust(max(blocks, 1) * 512, b"\0")
    itemsize = 2 if dtype == "SHORT_INTEGER" else 4
    expected = -(-frames // fpg) * fpg * ppf * n_ch * itemsize
    size = draw(st.one_of(st.just(expected), st.integers(0, expected + 64)))
    body = draw(st.binary(min_size=size, max_size=size))
    return header + body


@FUZZ
@given(plausible_files())
def test_plausible_headers(buf: bytes) -> None:
    _decode(buf)


_valid = encode_rpc3(TimeHistory(("A", "B"), ("g", "mm"), 256.0,
                                 np.random.default_rng(0).normal(size=(300, 2))),
                     pts_per_frame=64, frames_per_group=2)


@FUZZ
@given(st.lists(st.tuples(st.integers(0, len(_valid) - 1), st.integers(0, 255)), max_size=8),
       st.integers(0, len(_valid)))
def test_mutated_valid_file(edits: list[tuple[int, int]], cut: int) -> None:
    buf = bytearray(_valid)
    for pos, val in edits:
        buf[pos] = val
    _decode(bytes(buf[:cut]))
