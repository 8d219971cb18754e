"""The interface definitions (``msg_defs/``) as text, and a rosbags type store that knows them.

The same ``.msg`` files are compiled into ``coach_rig_msgs`` for rclpy and registered here from
their text for bag I/O, so bags are readable and writable without a ROS runtime and carry the
same RIHS01 type hash as the compiled message.
"""

from __future__ import annotations

import os
import sys
from functools import cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from coach_rig_ros.errors import CoachRigError

PACKAGE = "coach_rig_msgs"
CHANNEL_BLOCK = f"{PACKAGE}/msg/ChannelBlock"
ITERATION_STATUS = f"{PACKAGE}/msg/IterationStatus"
CORRELATION_REPORT = f"{PACKAGE}/msg/CorrelationReport"
MESSAGES = ("ChannelBlock", "IterationStatus", "CorrelationReport", "BlockAck")


class MsgDefError(CoachRigError):
    """The interface definitions cannot be found."""


def _candidate_dirs() -> list[Path]:
    here = Path(__file__).resolve().parent
    dirs = [here.parent / "msg_defs" / "msg", here / "data" / "msg"]
    for prefix in [*os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep), sys.prefix]:
        if prefix:
            dirs.append(Path(prefix) / "share" / PACKAGE / "msg")
    return dirs


@cache
def msg_text(name: str) -> str:
    """Text of ``msg_defs/msg/<name>.msg``."""
    for d in _candidate_dirs():
        p = d / f"{name}.msg"
        if p.is_file():
            return p.read_text(encoding="utf-8")
    raise MsgDefError(f"{PACKAGE}/msg/{name}.msg not found in "
                      f"{', '.join(str(d) for d in _candidate_dirs())}")


@cache
def typestore() -> Typestore:
    """ROS 2 Kilted type store plus this project's messages."""
    store = get_typestore(Stores.ROS2_KILTED)
    types = {}
    for name in MESSAGES:
        types.update(get_types_from_msg(msg_text(name), f"{PACKAGE}/msg/{name}"))
    store.register(types)
    return store
