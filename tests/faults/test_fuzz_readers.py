"""Random bytes and plausible-but-broken inputs to the bag and config readers: nothing escapes
but the project's documented error types."""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coach_rig_ros.bags import MEASURED_TOPIC, BagError, read_bag, write_bag
from coach_rig_ros.channels import load_catalog
from coach_rig_ros.config import ConfigError
from coach_rig_ros.sample_data import random_channels

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def good_bag() -> Path:
    d = Path(tempfile.mkdtemp())
    write_bag(d / "good", {MEASURED_TOPIC: random_channels(2.0, 512.0, ("ACFNHZ", "DFAVZ"))},
              block_size=64)
    yield d / "good"
    shutil.rmtree(d)


def _copy(good: Path) -> Path:
    d = Path(tempfile.mkdtemp())
    shutil.copytree(good, d / "good")
    return d / "good"


@SETTINGS
@given(data=st.binary(min_size=0, max_size=4096))
def test_random_mcap_bytes(good_bag: Path, data: bytes) -> None:
    bag = _copy(good_bag)
    try:
        (bag / "good.mcap").write_bytes(data)
        with pytest.raises(BagError):
            read_bag(bag)
    finally:
        shutil.rmtree(bag.parent)


@SETTINGS
@given(edits=st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), min_size=1,
                      max_size=20), cut=st.one_of(st.none(), st.integers(0, 10**6)))
def test_mutated_mcap(good_bag: Path, edits: list[tuple[int, int]], cut: int | None) -> None:
    bag = _copy(good_bag)
    try:
        raw = bytearray((bag / "good.mcap").read_bytes())
        for pos, val in edits:
            raw[pos % len(raw)] = val
        if cut is not None:
            raw = raw[: cut % len(raw)]
        (bag / "good.mcap").write_bytes(bytes(raw))
        with contextlib.suppress(BagError):  # a harmless edit (padding) may still read fine
            read_bag(bag)
    finally:
        shutil.rmtree(bag.parent)


@SETTINGS
@given(text=st.text(max_size=400))
def test_random_metadata_yaml(good_bag: Path, text: str) -> None:
    bag = _copy(good_bag)
    try:
        (bag / "metadata.yaml").write_text(text)
        with contextlib.suppress(BagError):
            read_bag(bag)
    finally:
        shutil.rmtree(bag.parent)


_scalar = st.one_of(st.none(), st.booleans(), st.integers(-5, 5), st.floats(allow_nan=True),
                    st.text(max_size=8))
_value = st.recursive(_scalar, lambda c: st.one_of(st.lists(c, max_size=4),
                                                   st.dictionaries(st.text(max_size=8), c,
                                                                   max_size=4)), max_leaves=12)
_channel = st.fixed_dictionaries(
    {"name": st.text(min_size=1, max_size=6), "quantity": st.sampled_from(
        ["acceleration", "stroke", "force", "strain", "speed"]),
     "unit": st.sampled_from(["g", "mm", "N", "um/m", "kN"]),
     "direction": st.sampled_from(["x", "y", "z", "w"]), "sign": st.sampled_from([1, -1, 0]),
     "location": st.lists(st.floats(-10, 10), min_size=2, max_size=4),
     "recorded": st.booleans(), "description": st.text(max_size=10)},
    optional={"extra": _value, "frame": st.sampled_from(["body", "wheel", "road"])})


@SETTINGS
@given(doc=st.one_of(_value, st.fixed_dictionaries(
    {"schema_version": st.integers(0, 2), "channels": st.lists(_channel, max_size=4)})))
def test_random_catalogs(tmp_path: Path, doc: object) -> None:
    import yaml

    p = tmp_path / "cat.yaml"
    p.write_text(yaml.safe_dump(doc))
    try:
        load_catalog(p)
    except ConfigError:
        pass
    finally:
        from coach_rig_ros import channels

        channels._load_cached.cache_clear()


def test_an_mcap_cut_right_after_its_magic_is_a_bag_error(good_bag: Path) -> None:
    """Found by the fuzzer above: rosbags raised TypeError (``ord`` of an empty read)."""
    bag = _copy(good_bag)
    try:
        raw = (bag / "good.mcap").read_bytes()
        (bag / "good.mcap").write_bytes(raw[:8])
        with pytest.raises(BagError, match="corrupt"):
            read_bag(bag)
    finally:
        shutil.rmtree(bag.parent)
