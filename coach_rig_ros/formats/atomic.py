"""Atomic file output: a failure never leaves a partial file behind.

Every writer in :mod:`coach_rig_ros.formats` writes through :func:`atomic_write`: the bytes go to
a temporary file in the destination directory (same file system, so the final rename is atomic),
are flushed and ``fsync``-ed, and only then ``os.replace``-d onto the target. If the body raises,
the temporary file is removed and an existing target is left untouched.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "wb", encoding: str | None = None,
                 newline: str | None = None) -> Iterator[IO]:  # type: ignore[type-arg]
    """Open a temporary sibling of ``path`` for writing; rename it onto ``path`` on success.

    Args:
        path: final output path; its directory must exist.
        mode: ``"wb"`` (binary) or ``"w"`` (text).
        encoding, newline: passed to :func:`open` in text mode.

    Yields:
        The open temporary file. On an exception inside the ``with`` block the temporary file
        is deleted and the exception propagates; ``path`` is not created or modified.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_write: mode must be 'wb' or 'w', got {mode!r}")
    target = Path(path)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp",
                                    dir=target.parent if str(target.parent) else ".")
    tmp = Path(tmp_name)
    try:
        os.fchmod(fd, 0o644)  # mkstemp creates 0600; outputs are ordinary shared files
        with os.fdopen(fd, mode, encoding=encoding, newline=newline) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
