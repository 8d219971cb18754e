r"""RPC-style drive-signal iteration on a generic plant (thesis 2.9.1, Figure 10).

A *plant* is anything that plays a drive (samples x m, drive units: m or N) and returns the
responses (samples x n, response units) — the rig + coach simulation, or a test system.

**Overview** (the steps, equations and the FRF update in detail: :mod:`.loop`): system
identification with a noise drive (H1, eq. 49-51), the regularised weighted inverse ``J``
(eq. 52-54), the initial drive :math:`u_0 = J\,w` (eq. 53), the iteration
:math:`u_i = u_b + \alpha\,\mathrm{diag}(g)\,J\,(w - y_b)` (optionally Anderson-accelerated),
TDDI metrics per iteration (eq. 55-57), a divergence guard that reverts and reduces the gain,
and the stop at ``target_tddi`` or ``max_iterations``; optionally the FRF is re-estimated from
every accepted iteration record (``frf_update``).

The run is resumable: all progress lives in an immutable :class:`IterationState` (drives,
responses, accumulated spectra, gain, history); :meth:`RPCIteration.step` advances by exactly one
plant run, so a node can checkpoint (:mod:`~coach_rig_ros.iteration.checkpoint`) between calls
and a resumed run reproduces the uninterrupted one exactly.

**Modules** (each public name below is re-exported here):

* :mod:`.config` — :class:`IterationConfig` (YAML ``iteration`` section), :class:`IterationError`,
  :class:`IterationConfigError`.
* :mod:`.state` — :class:`IterationRecord`, :class:`IterationHistory` (``iteration.json``),
  :class:`IterationState`, :class:`IterationResult`, :data:`Status`, :func:`target_digest`.
* :mod:`.loop` — the algorithm: :class:`Plant`, :func:`identify`, :class:`RPCIteration`,
  :func:`relative_damage`, :data:`ProgressCallback`, :data:`DrelFunction`.
"""

from __future__ import annotations

from coach_rig_ros.iteration.rpc.config import (
    IterationConfig,
    IterationConfigError,
    IterationError,
)
from coach_rig_ros.iteration.rpc.loop import (
    DrelFunction,
    Plant,
    ProgressCallback,
    RPCIteration,
    identify,
    relative_damage,
)
from coach_rig_ros.iteration.rpc.state import (
    IterationHistory,
    IterationRecord,
    IterationResult,
    IterationState,
    Status,
    target_digest,
)

__all__ = [
    "DrelFunction",
    "IterationConfig",
    "IterationConfigError",
    "IterationError",
    "IterationHistory",
    "IterationRecord",
    "IterationResult",
    "IterationState",
    "Plant",
    "ProgressCallback",
    "RPCIteration",
    "Status",
    "identify",
    "relative_damage",
    "target_digest",
]
