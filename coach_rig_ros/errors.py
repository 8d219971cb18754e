"""Error hierarchy.

Every module raises its own subclass of :class:`CoachRigError` with a message that names the file,
key, topic or channel at fault, so that callers and tests can catch exactly what they expect and
the CLI can print a one-line reason instead of a traceback.
"""

from __future__ import annotations

from enum import IntEnum


class CoachRigError(Exception):
    """Base class of every error this project raises on purpose."""


class ExitCode(IntEnum):
    """Exit codes of the nodes and the CLI: one meaning per number.

    ``BAD_INPUT``: a received stream or job input is wrong (gap, changed channels, NaN, invalid
    request) -- the message names topic, seq and channel; ``DIVERGED``: the simulator's
    integration diverged; ``STREAM_LOST``: an expected producer disappeared or went silent;
    ``REPORT_FAILED``: the analyzer could not make its report.
    """

    OK = 0
    ERROR = 1
    USAGE = 2
    BAD_INPUT = 3
    DIVERGED = 4
    STREAM_LOST = 5
    REPORT_FAILED = 6
