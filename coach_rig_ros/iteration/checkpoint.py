"""Atomic checkpoints of a drive-signal iteration: save after every iteration, load, resume.

A checkpoint directory holds

* ``checkpoint_<NNNN>.npz`` — the arrays of :class:`~coach_rig_ros.iteration.rpc.IterationState`
  (current and best drive and response, FRF and accumulated spectra), ``NNNN`` = next
  iteration index;
* ``checkpoint.json`` — the manifest: format tag and version, the config, the scalar state, the
  iteration history, the name of its npz file and that file's SHA-256.

Write order makes the pair consistent whatever moment the process is killed: the npz is written
under a new name (temp file + ``fsync`` + ``os.replace``, :func:`coach_rig_ros.formats.atomic.
atomic_write`), then the manifest is replaced atomically the same way, and only then older npz
files are removed. A reader therefore always finds the manifest of the last *completed*
iteration together with the npz it names. A truncated, edited or mismatched file fails the
SHA-256 / format checks with a :class:`CheckpointError` naming the file.

Resuming (:func:`resume`) rebuilds the :class:`~coach_rig_ros.iteration.rpc.RPCIteration` from
the checkpoint; arrays are stored bit-exact, so the continued run gives the same result as an
uninterrupted one.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import zipfile
from pathlib import Path
from typing import Any, get_args

import numpy as np

from coach_rig_ros.config import ConfigError
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.formats.atomic import atomic_write
from coach_rig_ros.iteration.frf import FRFResult
from coach_rig_ros.iteration.rpc import (
    DrelFunction,
    IterationConfig,
    IterationError,
    IterationHistory,
    IterationState,
    Plant,
    ProgressCallback,
    RPCIteration,
    Status,
    relative_damage,
)

FORMAT = "coach_rig_ros.iteration.checkpoint"
VERSION = 1
MANIFEST = "checkpoint.json"
_FRF_FIELDS = ("freq", "H", "coherence", "Suu", "Syu", "Syy")
_STATE_ARRAYS = ("drive", "response", "best_drive", "best_response", "past_drives",
                 "past_residuals")


class CheckpointError(CoachRigError):
    """Missing, corrupt or inconsistent checkpoint; the message names the file."""


@dataclasses.dataclass(frozen=True)
class Checkpoint:
    """A loaded checkpoint: the config and the state to continue from."""

    config: IterationConfig
    state: IterationState
    path: Path


def _float_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def save_checkpoint(directory: str | Path, config: IterationConfig,
                    state: IterationState) -> Path:
    """Write ``state`` (and ``config``) atomically into ``directory``; returns the manifest path.

    The directory is created if needed. Call after every :meth:`RPCIteration.step`
    (``RPCIteration.run(after_step=lambda it: save_checkpoint(d, it.config, it.state))``).
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = {}
    for name in _STATE_ARRAYS:
        a = getattr(state, name)
        if a is not None:
            arrays[name] = np.asarray(a)
    if state.frf is not None:
        for name in _FRF_FIELDS:
            arrays[f"frf_{name}"] = np.asarray(getattr(state.frf, name))
    buf = io.BytesIO()
    np.savez(buf, **arrays)  # type: ignore[arg-type]
    payload = buf.getvalue()
    npz_name = f"checkpoint_{state.next_iteration:04d}.npz"
    with atomic_write(d / npz_name, "wb") as fh:
        fh.write(payload)
    manifest = {
        "format": FORMAT,
        "version": VERSION,
        "npz": npz_name,
        "npz_sha256": hashlib.sha256(payload).hexdigest(),
        "config": config.to_dict(),
        "state": {
            "next_iteration": state.next_iteration,
            "gain": state.gain,
            "status": state.status,
            "mean_tddi": _float_or_none(state.mean_tddi),
            "best_mean_tddi": _float_or_none(state.best_mean_tddi),
            "target_digest": state.target_digest,
            "frf_n_segments": None if state.frf is None else state.frf.n_segments,
            "arrays": sorted(arrays),
        },
        "history": state.history.to_dict(),
    }
    path = d / MANIFEST
    with atomic_write(path, "w", encoding="utf-8") as fh:
        fh.write(json.dumps(manifest, indent=1, allow_nan=False))
    for old in d.glob("checkpoint_*.npz"):
        if old.name != npz_name:
            old.unlink(missing_ok=True)
    return path


def _fail(path: Path, what: str) -> CheckpointError:
    return CheckpointError(f"{path}: {what}")


def load_checkpoint(directory: str | Path) -> Checkpoint:
    """Load and verify the checkpoint in ``directory`` (format, version, SHA-256, shapes)."""
    d = Path(directory)
    path = d / MANIFEST
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise _fail(path, "no checkpoint manifest") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise _fail(path, f"cannot read checkpoint manifest ({exc})") from None
    try:
        man = json.loads(text)
    except json.JSONDecodeError as exc:
        raise _fail(path, f"corrupt checkpoint manifest (invalid JSON: {exc})") from None
    if not isinstance(man, dict) or man.get("format") != FORMAT:
        raise _fail(path, f"not an iteration checkpoint (format tag != {FORMAT!r})")
    if man.get("version") != VERSION:
        raise _fail(path, f"unsupported checkpoint version {man.get('version')!r} "
                          f"(expected {VERSION})")
    try:
        npz_path = d / str(man["npz"])
        sha = str(man["npz_sha256"])
        st = man["state"]
        cfg_dict = man["config"]
        hist_dict = man["history"]
    except (KeyError, TypeError) as exc:
        raise _fail(path, f"corrupt checkpoint manifest (missing {exc})") from None
    try:
        payload = npz_path.read_bytes()
    except OSError as exc:
        raise _fail(npz_path, f"checkpoint array file unreadable ({exc.strerror or exc})") from None
    if hashlib.sha256(payload).hexdigest() != sha:
        raise _fail(npz_path, "corrupt checkpoint array file (SHA-256 mismatch with "
                              f"{MANIFEST})")
    try:
        config = IterationConfig.from_dict(cfg_dict, source=f"{path}: config")
    except (ConfigError, IterationError) as exc:
        raise _fail(path, f"invalid config in checkpoint ({exc})") from None
    try:
        with np.load(io.BytesIO(payload), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise _fail(npz_path, f"corrupt checkpoint array file ({exc})") from None
    try:
        state = _state_from(st, arrays, IterationHistory.from_dict(hist_dict))
    except (KeyError, TypeError, ValueError, IterationError) as exc:
        raise _fail(path, f"inconsistent checkpoint state ({exc})") from None
    return Checkpoint(config, state, path)


def _state_from(st: dict[str, Any], arrays: dict[str, np.ndarray],
                history: IterationHistory) -> IterationState:
    frf = None
    if st["frf_n_segments"] is not None:
        parts = {name: arrays[f"frf_{name}"] for name in _FRF_FIELDS}
        frf = FRFResult(n_segments=float(st["frf_n_segments"]), **parts)
    got = {name: arrays.get(name) for name in _STATE_ARRAYS}
    if sorted(arrays) != sorted(st["arrays"]):
        raise ValueError(f"array set {sorted(arrays)} != manifest {sorted(st['arrays'])}")
    if len(history.records) != int(st["next_iteration"]):
        raise ValueError(f"{len(history.records)} history records for next iteration "
                         f"{st['next_iteration']}")

    if st["status"] not in get_args(Status):
        raise ValueError(f"unknown status {st['status']!r}")

    def num(v: Any) -> float:
        return math.inf if v is None else float(v)

    return IterationState(
        next_iteration=int(st["next_iteration"]), gain=float(st["gain"]),
        status=st["status"], frf=frf, drive=got["drive"], response=got["response"],
        mean_tddi=num(st["mean_tddi"]), best_drive=got["best_drive"],
        best_response=got["best_response"], best_mean_tddi=num(st["best_mean_tddi"]),
        history=history, target_digest=str(st["target_digest"]),
        past_drives=got["past_drives"], past_residuals=got["past_residuals"])


def resume(directory: str | Path, plant: Plant, target: np.ndarray, *,
           drel: DrelFunction | None = relative_damage,
           callback: ProgressCallback | None = None) -> RPCIteration:
    """An :class:`RPCIteration` continuing from the checkpoint in ``directory``.

    The target must be the one the run started with (checked by digest).
    """
    ck = load_checkpoint(directory)
    return RPCIteration(plant, target, ck.config, state=ck.state, drel=drel, callback=callback)
