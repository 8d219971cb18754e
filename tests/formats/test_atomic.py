from __future__ import annotations

from pathlib import Path

import pytest

from coach_rig_ros.formats.atomic import atomic_write


def test_success_replaces(tmp_path: Path) -> None:
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    with atomic_write(target) as fh:
        fh.write(b"new")
    assert target.read_bytes() == b"new"
    assert [p.name for p in tmp_path.iterdir()] == ["out.bin"]


def _write_then_fail(target: Path) -> None:
    with atomic_write(target, "w") as fh:
        fh.write("partial")
        raise RuntimeError("boom")


def test_failure_leaves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError, match="boom"):
        _write_then_fail(target)
    assert list(tmp_path.iterdir()) == []
