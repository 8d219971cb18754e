from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.formats.rpc3 import (
    INT_FULL_SCALE_DEFAULT,
    Rpc3Error,
    decode_rpc3,
    encode_rpc3,
    parse_header,
    read_rpc3,
    read_rpc3_header,
    write_rpc3,
)
from coach_rig_ros.timehistory import TimeHistory

from .rpc_builder import STRUCT_CODES, build_rpc, demux_body, header_records, int16_params


@pytest.mark.parametrize("ext", [".rsp", ".drv", ".tim"])
@pytest.mark.parametrize(("ppf", "fpg"), [(1024, 1), (256, 4), (512, 2)])
def test_int16_round_trip_within_one_step(tmp_path: Path, history: TimeHistory, ext: str,
                                          ppf: int, fpg: int) -> None:
    path = write_rpc3(history, tmp_path / f"run{ext}", pts_per_frame=ppf, frames_per_group=fpg)
    hdr = read_rpc3_header(path)
    back = read_rpc3(path)
    assert back.names == history.names
    assert back.units == history.units
    assert back.sample_rate == 512.0
    assert back.n_samples == history.n_samples
    steps = np.array([c.scale for c in hdr.channels])
    err = np.abs(back.data - history.data) / steps
    assert err.max() <= 0.5 + 1e-9  # rounding: half a quantisation step
    # the scale is max|x| / INT_FULL_SCALE, so the peak uses the full integer range
    peak = np.abs(history.data).max(axis=0)
    np.testing.assert_allclose(steps[:3], peak[:3] / INT_FULL_SCALE_DEFAULT)
    assert steps[3] == 1.0  # all-zero channel
    assert hdr.time_type == ("DRIVE" if ext == ".drv" else "RESPONSE")
    assert hdr.pts_per_group == ppf * fpg
    assert path.stat().st_size == hdr.header_bytes + (
        -(-history.n_samples // (ppf * fpg)) * ppf * fpg * 4 * 2)


@pytest.mark.parametrize("byte_order", ["<", ">"])
def test_float_round_trip_exact(tmp_path: Path, history: TimeHistory, byte_order: str) -> None:
    exact = TimeHistory(history.names, history.units, 1000.0,
                        history.data.astype(np.float32).astype(np.float64))
    path = write_rpc3(exact, tmp_path / "f.rsp", data_type="FLOATING_POINT",
                      byte_order=byte_order)
    back = read_rpc3(path)
    assert np.array_equal(back.data, exact.data)
    assert back.sample_rate == 1000.0
    assert read_rpc3_header(path).format == ("BINARY_IEEE_LITTLE_END" if byte_order == "<"
                                             else "BINARY_IEEE_BIG_END")


def test_reads_hand_built_file_per_spec_layout() -> None:
    """File built sample by sample from the spec (not by our writer), DELTA_T printed E-format."""
    rng = np.random.default_rng(1)
    n, ppf, ppg = 1300, 256, 512  # 6 frames (last one partly padding), 3 groups
    q = rng.integers(-32752, 32753, size=(n, 3))
    scales = [1e-3, 0.5, 2.0]
    frames = -(-n // ppf)
    q_pad = np.vstack([q, np.repeat(q[-1:], frames * ppf - n, axis=0)])
    buf = build_rpc(int16_params(["A", "B", "C"], ["g", "mm", "N"], scales, 1 / 204.8, ppf,
                                 ppg, frames), demux_body(q_pad, ppg))
    th = decode_rpc3(buf, "hand.rsp")
    assert th.names == ("A", "B", "C")
    assert th.sample_rate == 204.8  # 1/4.882812E-03 snapped
    assert th.n_samples == frames * ppf  # no SAMPLES keyword: all stored samples
    np.testing.assert_array_equal(th.data[:n], q * np.array(scales))


def test_reads_unpadded_last_group() -> None:
    rng = np.random.default_rng(2)
    n, ppf, ppg = 768, 256, 512  # 3 frames: group 2 holds one frame only
    q = rng.integers(-1000, 1000, size=(n, 2))
    params = int16_params(["A", "B"], ["g", "g"], [1.0, 1.0], 0.01, ppf, ppg, 3)
    padded = decode_rpc3(build_rpc(params, demux_body(q, ppg)), "p.rsp")
    unpadded = decode_rpc3(build_rpc(params, demux_body(q, ppg, pad_last_group=False)), "u.rsp")
    np.testing.assert_array_equal(padded.data, q)
    np.testing.assert_array_equal(unpadded.data, q)
    assert not parse_header(build_rpc(params, demux_body(q, ppg, pad_last_group=False)),
                            "u").padded_last_group


def test_channel_selection(tmp_path: Path, history: TimeHistory) -> None:
    path = write_rpc3(history, tmp_path / "a.rsp", data_type="FLOATING_POINT")
    sub = read_rpc3(path, ["FFAVZ", "ACFNHX"])
    assert sub.names == ("FFAVZ", "ACFNHX")
    with pytest.raises(Rpc3Error, match=r"a\.rsp.*NOPE"):
        read_rpc3(path, ["NOPE"])


def test_padding_repeats_last_value(history: TimeHistory) -> None:
    buf = encode_rpc3(history, data_type="FLOATING_POINT", pts_per_frame=1024)
    raw = np.frombuffer(buf, "<f4", offset=parse_header(buf).header_bytes)
    per_ch = raw.reshape(-1, 4, 1024).transpose(1, 0, 2).reshape(4, -1)
    assert np.all(per_ch[0, history.n_samples:] == np.float32(history.data[-1, 0]))


# ---- bad files ---------------------------------------------------------------------------


def _good(history: TimeHistory) -> bytes:
    return encode_rpc3(history, pts_per_frame=256)


def test_truncated_data_names_file(tmp_path: Path, history: TimeHistory) -> None:
    path = tmp_path / "cut.rsp"
    good = _good(history)  # 1500 samples, 256-point groups: 6 groups of 4 x 512 bytes
    path.write_bytes(good[:-100])
    with pytest.raises(Rpc3Error, match=r"cut\.rsp: data truncated in group 6 of 6, channel 4 "
                                        r"'TCX03_HB': CHANNELS=4"):
        read_rpc3(path)
    path.write_bytes(good[:parse_header(good).header_bytes + 5 * 2048 + 700])
    with pytest.raises(Rpc3Error, match=r"group 6 of 6, channel 2 'DFAHZ'"):
        read_rpc3(path)


def test_truncated_header(tmp_path: Path, history: TimeHistory) -> None:
    path = tmp_path / "head.rsp"
    path.write_bytes(_good(history)[:700])
    with pytest.raises(Rpc3Error, match=r"head\.rsp: keyword NUM_HEADER_BLOCKS=\d+ needs"):
        read_rpc3(path)


def _edit(buf: bytes, key: str, value: str | None) -> bytes:
    """Replace (or blank out, value None) one header record."""
    hdr = parse_header(buf)
    out = bytearray(buf)
    for i in range(hdr.header_bytes // 128):
        if out[i * 128:i * 128 + 32].split(b"\0")[0].decode() == key:
            rec = b"\0" * 128 if value is None else (key.encode().ljust(32, b"\0")
                                                     + value.encode().ljust(96, b"\0"))
            out[i * 128:(i + 1) * 128] = rec
            return bytes(out)
    raise AssertionError(key)


def test_channel_count_mismatch_names_channel(history: TimeHistory) -> None:
    buf = _edit(_good(history), "CHANNELS", "5")
    with pytest.raises(Rpc3Error, match=r"x\.rsp: missing keyword DESC\.CHAN_5 \(channel 5 of "
                                        r"CHANNELS=5\)"):
        decode_rpc3(buf, "x.rsp")
    buf = _edit(_good(history), "CHANNELS", "3")
    with pytest.raises(Rpc3Error, match=r"CHANNELS=3 but the header describes more channels "
                                        r"\(DESC\.CHAN_4"):
        decode_rpc3(buf, "x.rsp")


def test_missing_keyword(history: TimeHistory) -> None:
    with pytest.raises(Rpc3Error, match=r"x\.rsp: missing keyword DELTA_T"):
        decode_rpc3(_edit(_good(history), "DELTA_T", None), "x.rsp")
    with pytest.raises(Rpc3Error, match=r"missing keyword SCALE\.CHAN_2 \(channel 2 'DFAHZ'"):
        decode_rpc3(_edit(_good(history), "SCALE.CHAN_2", None), "x.rsp")


@pytest.mark.parametrize(("key", "value", "match"), [
    ("FRAMES", "many", r"keyword FRAMES: not a number: 'many'"),
    ("FRAMES", "2.5", r"keyword FRAMES: not an integer"),
    ("DELTA_T", "-0.1", r"keyword DELTA_T must be > 0"),
    ("DELTA_T", "nan", r"keyword DELTA_T: not a finite number"),
    ("SCALE.CHAN_3", "0", r"SCALE\.CHAN_3 \(channel 'FFAVZ'\) is zero"),
    ("PTS_PER_GROUP", "300", r"PTS_PER_GROUP=300 is not a multiple of PTS_PER_FRAME=256"),
    ("DATA_TYPE", "DOUBLE", r"keyword DATA_TYPE: unsupported 'DOUBLE'"),
    ("FORMAT", "ASCII", r"keyword FORMAT: unsupported 'ASCII'"),
    ("FILE_TYPE", "MATRIX", r"keyword FILE_TYPE: only TIME_HISTORY"),
    ("UPPER_LIMIT.CHAN_1", "1.0.0", r"keyword UPPER_LIMIT\.CHAN_1: not a number"),
])
def test_bad_numbers_and_values(history: TimeHistory, key: str, value: str,
                                match: str) -> None:
    with pytest.raises(Rpc3Error, match=match):
        decode_rpc3(_edit(_good(history), key, value), "x.rsp")


def test_misplaced_position_keyword(history: TimeHistory) -> None:
    buf = bytearray(_good(history))
    buf[0:32] = b"FORMATX".ljust(32, b"\0")
    with pytest.raises(Rpc3Error, match=r"header record 1 must be keyword FORMAT"):
        decode_rpc3(bytes(buf), "x.rsp")


def test_full_scale_violation_writes_nothing(tmp_path: Path, history: TimeHistory) -> None:
    path = tmp_path / "drive.drv"
    with pytest.raises(Rpc3Error, match=r"drive\.drv: channel 'FFAVZ': full-scale violation"):
        write_rpc3(history, path, scales=[None, None, 0.01, None])  # 4000 N > 327.52 N
    assert list(tmp_path.iterdir()) == []
    # an existing file is left untouched
    path.write_bytes(b"old")
    with pytest.raises(Rpc3Error):
        write_rpc3(history, path, scales=[None, None, 0.01, None])
    assert path.read_bytes() == b"old"
    assert list(tmp_path.iterdir()) == [path]


def test_fixed_scale_within_range(tmp_path: Path, history: TimeHistory) -> None:
    path = write_rpc3(history, tmp_path / "d.drv", scales=[None, None, 0.25, None])
    assert read_rpc3_header(path).channels[2].scale == 0.25
    back = read_rpc3(path)
    assert np.abs(back.data[:, 2] - history.data[:, 2]).max() <= 0.125


def test_nan_rejected(tmp_path: Path, history: TimeHistory) -> None:
    data = history.data.copy()
    data[10, 1] = np.nan
    bad = TimeHistory(history.names, history.units, 512.0, data)
    with pytest.raises(Rpc3Error, match=r"n\.rsp: channel\(s\) \['DFAHZ'\] contain NaN"):
        write_rpc3(bad, tmp_path / "n.rsp")
    assert not (tmp_path / "n.rsp").exists()


# ---- data types and byte orders, oracle: bytes laid out by the spec ------------------------

VARIANTS = [("BINARY_IEEE_LITTLE_END", "SHORT_INTEGER"), ("BINARY_IEEE_BIG_END", "SHORT_INTEGER"),
            ("BINARY", "FLOATING_POINT"), ("BINARY_IEEE_LITTLE_END", "FLOATING_POINT"),
            ("BINARY_IEEE_BIG_END", "FLOATING_POINT")]


def _samples(data_type: str, n: int, n_ch: int) -> np.ndarray:
    """int16 codes, or float32-exact values with awkward bit patterns (sign, tiny, huge)."""
    rng = np.random.default_rng(11)
    if data_type == "SHORT_INTEGER":
        return rng.integers(-32752, 32753, size=(n, n_ch))
    x = (rng.normal(size=(n, n_ch)) * 10.0 ** rng.integers(-6, 7, size=(n, n_ch)))
    x[:4, 0] = [-0.0, 1e-40, -3.0e38, 123.456]  # signed zero, subnormal, near float32 max
    return x.astype(np.float32).astype(np.float64)


@pytest.mark.parametrize(("fmt", "data_type"), VARIANTS)
@pytest.mark.parametrize("pad_last_group", [True, False])
def test_reads_hand_built_variants(fmt: str, data_type: str, pad_last_group: bool) -> None:
    n, ppf, ppg = 700, 128, 256  # 6 frames (the last one partly), 3 groups, last one half full
    frames = -(-n // ppf)
    values = _samples(data_type, frames * ppf, 2)
    scales = [2.5e-3, 4.0] if data_type == "SHORT_INTEGER" else [1.0, 1.0]
    params = int16_params(["Fz", "Acc"], ["N", "g"], scales, 1 / 256.0, ppf, ppg, frames,
                          data_type=data_type) + [("SAMPLES", str(n))]
    body = demux_body(values, ppg, pad_last_group=pad_last_group,
                      code=STRUCT_CODES[fmt, data_type])
    th = decode_rpc3(build_rpc(params, body, fmt=fmt), "v.rsp")
    assert th.names == ("Fz", "Acc") and th.units == ("N", "g")
    assert th.sample_rate == 256.0 and th.n_samples == n
    expected = values[:n] * np.array(scales) if data_type == "SHORT_INTEGER" else values[:n]
    np.testing.assert_array_equal(th.data, expected)
    if data_type == "FLOATING_POINT":
        assert np.signbit(th.data[0, 0]) and th.data[1, 0] == np.float32(1e-40)


@pytest.mark.parametrize("byte_order", ["<", ">"])
@pytest.mark.parametrize("data_type", ["SHORT_INTEGER", "FLOATING_POINT"])
def test_writer_lays_out_bytes_by_spec(history: TimeHistory, byte_order: str,
                                       data_type: str) -> None:
    ppf, fpg = 256, 2
    buf = encode_rpc3(history, data_type=data_type, pts_per_frame=ppf, frames_per_group=fpg,
                      byte_order=byte_order)
    recs = header_records(buf)
    fmt = "BINARY_IEEE_BIG_END" if byte_order == ">" else "BINARY_IEEE_LITTLE_END"
    assert [k for k, _ in recs[:3]] == ["FORMAT", "NUM_HEADER_BLOCKS", "NUM_PARAMS"]
    params = dict(recs)
    assert params["FORMAT"] == fmt and params["DATA_TYPE"] == data_type
    assert int(params["NUM_PARAMS"]) == len(recs)
    assert (params["PTS_PER_FRAME"], params["PTS_PER_GROUP"]) == (str(ppf), str(ppf * fpg))
    n = history.n_samples
    frames = -(-n // ppf)
    assert (params["FRAMES"], params["SAMPLES"]) == (str(frames), str(n))
    if data_type == "SHORT_INTEGER":
        scales = np.array([float(params[f"SCALE.CHAN_{c}"]) for c in range(1, 5)])
        values = np.rint(history.data / scales)
    else:
        values = history.data.astype(np.float32)
    header_bytes = int(params["NUM_HEADER_BLOCKS"]) * 512
    expected = demux_body(values, ppf * fpg, code=STRUCT_CODES[fmt, data_type])
    assert buf[header_bytes:] == expected  # padded to whole groups with each last sample


def test_byte_order_is_not_guessed() -> None:
    """FORMAT decides the byte order: big-endian bytes labelled little endian read swapped."""
    th = TimeHistory(("A",), ("N",), 100.0, np.full((300, 1), 1.0))
    big = encode_rpc3(th, data_type="FLOATING_POINT", byte_order=">")
    assert decode_rpc3(big, "b.rsp").data[0, 0] == 1.0
    relabelled = bytearray(big)
    relabelled[32:128] = b"BINARY_IEEE_LITTLE_END".ljust(96, b"\0")
    swapped = struct.unpack("<f", struct.pack(">f", 1.0))[0]  # 0x0000803F, about 4.6e-41
    np.testing.assert_array_equal(decode_rpc3(bytes(relabelled), "x.rsp").data, swapped)
