r"""The on-disk cache of the reductions: keys, checksummed ``.npz`` files, locks.

Flex bodies are cached on disk as ``.npz`` keyed by a SHA-256 of every input (matrices,
interface dof, options, points, strain operators, code version), written atomically (temporary
file + ``os.replace``) and verified on load (key and content checksum); a corrupt file is
rebuilt. Beside them, the largest reduction of a model (the same key without the mode count) is
kept as a :class:`~.ladder.CBLadder` file, from which :func:`~.build.build_flex_body` cuts every
smaller count. The code version in the key is :func:`_code_fingerprint`, a digest of the source
files listed in :data:`_FINGERPRINT_FILES`.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import logging
import os
import tempfile
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros.structure.craig_bampton.reduction import CraigBamptonError

try:
    import fcntl
except ImportError:  # not POSIX: no inter-process lock
    fcntl = None  # type: ignore[assignment]

log = logging.getLogger(__name__)

CACHE_VERSION = "cb-v2"


def default_cache_dir() -> Path:
    """``$COACH_RIG_CACHE`` or ``~/.cache/coach_rig_ros``."""
    env = os.environ.get("COACH_RIG_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "coach_rig_ros"


_FINGERPRINT_FILES = (
    "craig_bampton/reduction.py",
    "craig_bampton/ladder.py",
    "craig_bampton/cache.py",
    "craig_bampton/build.py",
    "beam.py",
    "modeshapes.py",
    "flexbody.py",
)
"""The source files (relative to ``coach_rig_ros/structure/``) hashed into every cache key:
each module of this package that computes, cuts, stores or reads back a reduction (all but
``__init__.py``, which only re-exports) and the structure modules they build on. A new module
of the package that affects the numbers belongs here (``tests/structure/test_craig_bampton.py``
checks that every module of the package is listed)."""


@functools.cache
def _code_fingerprint() -> bytes:
    """Digest of the reduction code itself: a cache entry written by other code (an edit of
    this package between runs) never matches, even for identical K and M. Every file of
    :data:`_FINGERPRINT_FILES` is our own source, so a missing one is an error
    (:class:`~.reduction.CraigBamptonError`), never skipped."""
    h = hashlib.sha256()
    structure = Path(__file__).resolve().parent.parent
    for name in _FINGERPRINT_FILES:
        f = structure / name
        try:
            code = f.read_bytes()
        except OSError as exc:
            raise CraigBamptonError(f"cannot fingerprint the reduction code, {f}: {exc}"
                                    ) from None
        h.update(f"{name}\0{len(code)}\0".encode())
        h.update(code)
    return h.digest()


def _digest(parts: list[Any]) -> str:
    h = hashlib.sha256(CACHE_VERSION.encode())
    h.update(_code_fingerprint())
    for p in parts:
        if isinstance(p, np.ndarray):
            a = np.ascontiguousarray(p)
            h.update(str((a.dtype.str, a.shape)).encode())
            h.update(a.tobytes())
        else:
            h.update(repr(p).encode())
    return h.hexdigest()


def _content_checksum(arrays: Mapping[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        if k == "checksum":
            continue
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _write_npz(path: Path, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]) -> None:
    """``arrays`` + JSON ``meta`` + content checksum, written atomically."""
    out = dict(arrays)
    out["meta"] = np.frombuffer(json.dumps(dict(meta)).encode(), dtype=np.uint8)
    out["checksum"] = np.frombuffer(_content_checksum(out).encode(), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **out)  # type: ignore[arg-type]  # numpy's stub: **kwds vs allow_pickle
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _read_npz(path: Path, key: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Arrays and meta of a :func:`_write_npz` file whose meta ``key`` is ``key`` (raises on a
    checksum or key mismatch)."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    if bytes(arrays["checksum"]).decode() != _content_checksum(arrays):
        raise ValueError("content checksum mismatch")
    meta = json.loads(bytes(arrays["meta"]).decode())
    if meta["key"] != key:
        raise ValueError("cache key mismatch")
    return arrays, meta


_LOCKS: dict[str, threading.Lock] = {}
_LOCKS_GUARD = threading.Lock()


@contextlib.contextmanager
def _ladder_lock(path: Path, key: str) -> Iterator[None]:
    """Exclusive use of one model's ladder: threads of this process (a lock per key) and other
    processes on the cache directory (``flock`` on ``path``, where available), so parallel
    builds of counts of one model wait for one eigen-solution instead of each running their
    own."""
    with _LOCKS_GUARD:
        lock = _LOCKS.setdefault(key, threading.Lock())
    with lock, contextlib.ExitStack() as stack:
        if fcntl is not None:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                fh = stack.enter_context(open(path, "a"))
            except OSError as exc:
                log.warning("cannot lock %s (%s); building without it", path, exc)
            else:
                fcntl.flock(fh, fcntl.LOCK_EX)
                stack.callback(fcntl.flock, fh, fcntl.LOCK_UN)
        yield
