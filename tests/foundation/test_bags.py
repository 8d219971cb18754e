from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.bags import (
    MEASURED_TOPIC,
    BagError,
    BagWriter,
    bag_info,
    read_bag,
    read_topics,
    write_bag,
)
from coach_rig_ros.blocks import Block, BlockAssembler, BlockError, split
from coach_rig_ros.channels import load_catalog
from coach_rig_ros.msgdefs import CHANNEL_BLOCK, typestore
from coach_rig_ros.sample_data import random_channels
from coach_rig_ros.timehistory import TimeHistory


@pytest.fixture(scope="module")
def history() -> TimeHistory:
    return random_channels(5.0, 512.0, seed=3)


def test_round_trip_is_exact(tmp_path: Path, history: TimeHistory) -> None:
    bag = write_bag(tmp_path / "b", {MEASURED_TOPIC: history}, block_size=100)
    back = read_bag(bag)
    assert back.names == history.names and back.units == history.units
    assert back.sample_rate == 512.0
    assert np.array_equal(back.data, history.data)
    assert back.start_time_ns == history.start_time_ns
    info = bag_info(bag)
    assert info.topics[0].message_count == -(-history.n_samples // 100)
    assert info.custom_data["producer"].startswith("coach_rig_ros")
    sel = read_bag(bag, channels=["DFAVZ", "ACFNHZ"])
    assert sel.names == ("DFAVZ", "ACFNHZ")
    assert np.array_equal(sel.data[:, 0], history.channel("DFAVZ"))


def test_mcap_reader_gives_identical_data_and_hash(tmp_path: Path,
                                                   history: TimeHistory) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = write_bag(tmp_path / "b", {MEASURED_TOPIC: history})
    chunks = []
    with open(bag / "b.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, _msg, decoded in reader.iter_decoded_messages():
            assert schema.name == CHANNEL_BLOCK and channel.topic == MEASURED_TOPIC
            assert list(decoded.names) == list(history.names)
            chunks.append(np.asarray(decoded.data, dtype=float).reshape(decoded.samples, -1))
    assert np.array_equal(np.concatenate(chunks), history.data)
    meta = (bag / "metadata.yaml").read_text()
    rihs = typestore().hash_rihs01(CHANNEL_BLOCK)
    assert rihs in meta and "type: coach_rig_msgs/msg/ChannelBlock" in meta
    compiled = Path(sys.prefix) / "share" / "coach_rig_msgs" / "msg" / "ChannelBlock.json"
    if compiled.is_file():  # the interface package compiled into the venv
        hashes = json.loads(compiled.read_text())["type_hashes"]
        assert hashes[0]["hash_string"] == rihs
    else:
        pytest.skip("coach_rig_msgs not compiled into this interpreter's prefix")


def test_writer_is_atomic(tmp_path: Path, history: TimeHistory) -> None:
    target = tmp_path / "b"
    with pytest.raises(RuntimeError), BagWriter(target) as bag:
        bag.write_history(MEASURED_TOPIC, history)
        raise RuntimeError("crash while writing")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []
    write_bag(target, {MEASURED_TOPIC: history})
    with pytest.raises(BagError, match="already exists"):
        write_bag(target, {MEASURED_TOPIC: history})


def _blocks(history: TimeHistory) -> list[Block]:
    return list(split(history, 128))


def _write_blocks(path: Path, blocks: list[Block]) -> Path:
    with BagWriter(path) as bag:
        bag.write_blocks(MEASURED_TOPIC, blocks)
    return path


def _replace(b: Block, **kw: object) -> Block:
    d = {k: getattr(b, k) for k in ("seq", "first_sample", "sample_rate", "names", "units",
                                    "data", "stamp_ns", "run_id", "end_of_run")}
    d.update(kw)
    return Block(**d)  # type: ignore[arg-type]


def test_missing_directory_and_metadata(tmp_path: Path) -> None:
    with pytest.raises(BagError, match=r"nope: bag not found"):
        read_bag(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match=r"empty: not a rosbag2 directory \(metadata.yaml missing"):
        read_bag(tmp_path / "empty")


def test_truncated_and_corrupt_mcap(tmp_path: Path, history: TimeHistory) -> None:
    bag = write_bag(tmp_path / "t", {MEASURED_TOPIC: history})
    mcap = bag / "t.mcap"
    raw = mcap.read_bytes()
    mcap.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(BagError, match=r"t: .*(corrupt|truncated|cannot open)"):
        read_bag(bag)
    bag2 = write_bag(tmp_path / "c", {MEASURED_TOPIC: history})
    raw = bytearray((bag2 / "c.mcap").read_bytes())
    raw[200:4000] = bytes(3800)
    (bag2 / "c.mcap").write_bytes(bytes(raw))
    with pytest.raises(BagError, match=r"c: .*(corrupt|truncated|cannot open)"):
        read_bag(bag2)


def test_unknown_message_type(tmp_path: Path) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = typestore()
    path = tmp_path / "s"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        w.write(conn, 1, ts.serialize_cdr(ts.types["std_msgs/msg/String"](data="x"),
                                          "std_msgs/msg/String"))
    with pytest.raises(BagError, match=r"s: no coach_rig_msgs/msg/ChannelBlock topic"):
        read_bag(path)
    with pytest.raises(BagError, match=r"topic /chatter has message type std_msgs/msg/String"):
        read_bag(path, topic="/chatter")
    with pytest.raises(BagError, match=r"no topic '/other'"):
        read_bag(path, topic="/other")


def test_missing_channels_listed(tmp_path: Path, history: TimeHistory) -> None:
    bag = write_bag(tmp_path / "b", {MEASURED_TOPIC: history.select(["ACFNHZ", "DFAVZ"])})
    with pytest.raises(BagError, match=r"topic /measured/sensors: missing channels "
                                       r"\['FFAVZ', 'TCX03_HB'\]"):
        read_bag(bag, channels=["ACFNHZ", "FFAVZ", "TCX03_HB"])


@pytest.mark.parametrize(("mutate", "match"), [
    (lambda bl: bl[:3] + bl[4:], r"seq 4: expected seq 3, gap \(1 blocks missing\)"),
    (lambda bl: bl[:3] + [bl[2]] + bl[3:], r"seq 2: expected seq 3, duplicate or reordered"),
    (lambda bl: bl[:3] + [_replace(bl[3], first_sample=bl[3].first_sample + 5)] + bl[4:],
     r"seq 3: first_sample 389 but 384 samples received"),
    (lambda bl: bl[:3] + [_replace(bl[3], sample_rate=1024.0)] + bl[4:],
     r"seq 3: sample rate 1024.0 Hz differs from 512.0 Hz"),
    (lambda bl: bl[:3] + [_replace(bl[3], names=bl[3].names[:-1] + ("EXTRA",))] + bl[4:],
     r"seq 3: channel set changed \(new \['EXTRA'\], missing \['TCX09_BAK'\]"),
])
def test_stream_faults_are_named(tmp_path: Path, history: TimeHistory, mutate: object,
                                 match: str) -> None:
    bag = _write_blocks(tmp_path / "b", mutate(_blocks(history)))  # type: ignore[operator]
    with pytest.raises(BagError, match=r"b: topic /measured/sensors " + match):
        read_bag(bag)


def test_nan_channel_is_reported_not_imported(tmp_path: Path, history: TimeHistory) -> None:
    data = history.data.copy()
    c = history.index("ACDOVY")
    data[1000:1010, c] = np.nan
    data[2000, c] = np.inf
    bad = TimeHistory(history.names, history.units, history.sample_rate, data,
                      history.start_time_ns)
    bag = write_bag(tmp_path / "n", {MEASURED_TOPIC: bad})
    with pytest.raises(BagError, match=r"non-finite values: ACDOVY samples 1000-1009"):
        read_bag(bag)
    th = read_topics(bag, allow_nonfinite=True)[MEASURED_TOPIC]
    assert np.isnan(th.channel("ACDOVY")[1005])


def test_assembler_rejects_blocks_after_end() -> None:
    th = random_channels(1.0, 512.0, ("ACFNHZ",), seed=0)
    asm = BlockAssembler("t")
    blocks = list(split(th, 100))
    for b in blocks:
        asm.add(b)
    assert asm.finished and np.array_equal(asm.result().data, th.data)
    with pytest.raises(BlockError, match="after end of run"):
        asm.add(_replace(blocks[0], seq=len(blocks)))


def test_catalog_units_in_bag(tmp_path: Path) -> None:
    cat = load_catalog()
    th = random_channels(1.0, 512.0, cat.recorded_names(), seed=2)
    back = read_bag(write_bag(tmp_path / "m", {MEASURED_TOPIC: th}))
    assert back.units == cat.units_of(cat.recorded_names())


def test_cached_read_follows_the_file_version(tmp_path: Path) -> None:
    from coach_rig_ros.bags import read_bag_cached, write_bag
    from coach_rig_ros.timehistory import TimeHistory

    p = tmp_path / "b"
    write_bag(p, {"/x": TimeHistory(("FL_Z",), ("m",), 512.0, np.zeros((256, 1)))})
    first = read_bag_cached(p)
    assert read_bag_cached(p) is first                  # one read per version
    write_bag(p, {"/x": TimeHistory(("FL_Z",), ("m",), 512.0, np.ones((384, 1)))},
              overwrite=True)
    again = read_bag_cached(p)
    assert again is not first and again.n_samples == 384
    with pytest.raises(BagError, match="cannot read the bag"):
        read_bag_cached(tmp_path / "missing")
