"""Error hierarchy.

Every module raises its own subclass of :class:`CoachRigError` with a message that names the file,
key, topic or channel at fault, so that callers and tests can catch exactly what they expect and
the CLI can print a one-line reason instead of a traceback.
"""

from __future__ import annotations


class CoachRigError(Exception):
    """Base class of every error this project raises on purpose."""
