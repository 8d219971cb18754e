"""The resumable state of a run and its records.

The run is resumable: all progress lives in an immutable :class:`IterationState` (drives,
responses, accumulated spectra, gain, history); :meth:`~.loop.RPCIteration.step` advances by
exactly one plant run, so a node can checkpoint (:mod:`~coach_rig_ros.iteration.checkpoint`)
between calls and a resumed run reproduces the uninterrupted one exactly.
:class:`IterationRecord` (metrics of one plant run) and :class:`IterationHistory` (all records,
``iteration.json``) round-trip through strict JSON; :func:`target_digest` ties a state to its
target.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from coach_rig_ros.iteration.frf import FRFResult
from coach_rig_ros.iteration.rpc.config import IterationError
from coach_rig_ros.jsonio import from_json_float, json_float

Status = Literal["identify", "running", "converged", "max_iterations", "stalled"]


@dataclass(frozen=True)
class IterationRecord:
    """Metrics of one iteration (one plant run).

    Attributes:
        iteration: index ``i`` of the drive :math:`u_i` (0 = ``J w``).
        tddi: TDDI per response channel (nan for a flat target channel).
        mean_tddi: mean over the weighted responses; ``inf`` for a non-finite response.
        max_tddi: maximum over the weighted responses.
        rms_error: RMS of ``w - y`` per response channel [response units].
        drel: relative pseudo-damage per response, or ``None`` when no ``drel`` function.
        gain: global gain used to form this drive (``None`` for iteration 0).
        accepted: False when the divergence guard reverted this iteration.
        frf_updated: whether H was re-estimated with this iteration's record.
        plant_seconds: wall time of the plant run [s].
    """

    iteration: int
    tddi: tuple[float, ...]
    mean_tddi: float
    max_tddi: float
    rms_error: tuple[float, ...]
    drel: tuple[float, ...] | None
    gain: float | None
    accepted: bool
    frf_updated: bool
    plant_seconds: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-able mapping; non-finite floats become ``null``."""
        d = dataclasses.asdict(self)
        for k in ("tddi", "rms_error", "drel"):
            if d[k] is not None:
                d[k] = [json_float(v) for v in d[k]]
        d["mean_tddi"] = json_float(self.mean_tddi)
        d["max_tddi"] = json_float(self.max_tddi)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> IterationRecord:
        """Inverse of :meth:`to_dict` (``null`` -> nan)."""
        try:
            return cls(
                iteration=int(d["iteration"]),
                tddi=tuple(from_json_float(v) for v in d["tddi"]),
                mean_tddi=from_json_float(d["mean_tddi"]),
                max_tddi=from_json_float(d["max_tddi"]),
                rms_error=tuple(from_json_float(v) for v in d["rms_error"]),
                drel=None if d["drel"] is None else tuple(from_json_float(v)
                                                          for v in d["drel"]),
                gain=None if d["gain"] is None else float(d["gain"]),
                accepted=bool(d["accepted"]),
                frf_updated=bool(d["frf_updated"]),
                plant_seconds=float(d["plant_seconds"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise IterationError(f"iteration record: invalid or missing field ({exc})") from None


@dataclass(frozen=True)
class IterationHistory:
    """All iteration records, in order; JSON round-trip via :meth:`to_json` / :meth:`from_json`.

    Attributes:
        records: one :class:`IterationRecord` per plant run after the identification.
        channels: response channel names (or ``r0..`` when none were given).
        mean_coherence: mean multiple coherence of the identification in the band.
    """

    records: tuple[IterationRecord, ...] = ()
    channels: tuple[str, ...] = ()
    mean_coherence: float | None = None

    def append(self, record: IterationRecord) -> IterationHistory:
        """A new history with ``record`` added."""
        return dataclasses.replace(self, records=(*self.records, record))

    @property
    def mean_tddi(self) -> np.ndarray:
        """Mean TDDI per iteration (including reverted ones)."""
        return np.array([r.mean_tddi for r in self.records])

    def to_dict(self) -> dict[str, Any]:
        """JSON-able mapping (``iteration.json`` content)."""
        return {"channels": list(self.channels),
                "mean_coherence": (None if self.mean_coherence is None
                                   else json_float(self.mean_coherence)),
                "records": [r.to_dict() for r in self.records]}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> IterationHistory:
        """Inverse of :meth:`to_dict`."""
        try:
            mc = d.get("mean_coherence")
            return cls(records=tuple(IterationRecord.from_dict(r) for r in d["records"]),
                       channels=tuple(str(c) for c in d["channels"]),
                       mean_coherence=None if mc is None else float(mc))
        except (KeyError, TypeError, AttributeError) as exc:
            raise IterationError(f"iteration history: invalid or missing field ({exc})") from None

    def to_json(self, indent: int | None = 1) -> str:
        """Strict JSON text (no NaN literals)."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    @classmethod
    def from_json(cls, text: str) -> IterationHistory:
        """Parse :meth:`to_json` output."""
        try:
            return cls.from_dict(json.loads(text))
        except json.JSONDecodeError as exc:
            raise IterationError(f"iteration history: invalid JSON ({exc})") from None


@dataclass(frozen=True)
class IterationState:
    """Everything needed to continue a run (checkpointed after every iteration).

    Attributes:
        next_iteration: index of the next drive to play.
        gain: current global gain :math:`\\alpha`.
        status: ``identify`` (no FRF yet), ``running`` or a final status.
        frf: current FRF with its accumulated spectra (``None`` before identification).
        drive, response: last accepted drive and response (base of the next update).
        mean_tddi: mean TDDI of the base.
        best_drive, best_response, best_mean_tddi: lowest mean TDDI so far.
        history: iteration records.
        target_digest: SHA-256 of the target, so a resume with other targets is refused.
        past_drives, past_residuals: the last ``anderson_depth + 1`` finite runs' drives
            ``(k, samples, m)`` and weighted evaluated residuals
            :math:`W^{1/2}(w - y)` ``(k, samples, n)`` (``acceleration: anderson`` only).
    """

    next_iteration: int
    gain: float
    status: Status
    frf: FRFResult | None
    drive: np.ndarray | None
    response: np.ndarray | None
    mean_tddi: float
    best_drive: np.ndarray | None
    best_response: np.ndarray | None
    best_mean_tddi: float
    history: IterationHistory
    target_digest: str
    past_drives: np.ndarray | None = None
    past_residuals: np.ndarray | None = None

    @property
    def done(self) -> bool:
        """True once converged, at max iterations or stalled."""
        return self.status in ("converged", "max_iterations", "stalled")


@dataclass(frozen=True)
class IterationResult:
    """Outcome of a run: the best drive, its response, the history and why it stopped."""

    drive: np.ndarray
    response: np.ndarray
    history: IterationHistory
    status: Status
    frf: FRFResult


def target_digest(target: np.ndarray) -> str:
    """SHA-256 over shape and float64 bytes of the target responses."""
    t = np.ascontiguousarray(target, dtype=np.float64)
    h = hashlib.sha256(repr(t.shape).encode())
    h.update(t.tobytes())
    return h.hexdigest()

