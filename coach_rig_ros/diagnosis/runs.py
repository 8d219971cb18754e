"""Extended-model runs: simulations of the nominal model plus effects, cached, correlated.

:class:`ExtendedRuns` runs ``TruthModel(spec, effects)`` in a :mod:`.setup` and correlates the
response against the measured history; :class:`SimulationCache` shares the simulations across
diagnoses (a simulation depends on model, excitation and extension, never on the measured
bag). With a ``remote`` function the runs go to a DDS worker pool instead (same numbers).
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from coach_rig_ros.diagnosis.setup import PipelineError, Setup
from coach_rig_ros.families import Effect
from coach_rig_ros.signals.correlation import CorrelationConfig, CorrelationResult, correlate
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.structure.threads import blas_threads
from coach_rig_ros.timehistory import TimeHistory


class SimulationCache:
    """Process-wide LRU of simulated histories keyed by (model, setup, effects).

    A simulation does not depend on the measured bag, only on the model, the excitation (track,
    speed, duration -- or the rig drive) and the extension -- so the screening design runs of
    one track are shared by every diagnosis in the process (and by a worker's successive
    tasks). Bounded by ``max_bytes`` of sample data; thread-safe.
    """

    def __init__(self, max_bytes: int = 512 * 2**20) -> None:
        self.max_bytes = max_bytes
        self._items: OrderedDict[tuple[Any, ...], TimeHistory] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self.hits = 0

    def get(self, key: tuple[Any, ...]) -> TimeHistory | None:
        with self._lock:
            h = self._items.get(key)
            if h is not None:
                self._items.move_to_end(key)
                self.hits += 1
            return h

    def put(self, key: tuple[Any, ...], history: TimeHistory) -> None:
        size = int(history.data.nbytes)
        with self._lock:
            if key in self._items or size > self.max_bytes:
                return
            self._items[key] = history
            self._bytes += size
            while self._bytes > self.max_bytes:
                _, old = self._items.popitem(last=False)
                self._bytes -= int(old.data.nbytes)

    def clear(self) -> None:
        with self._lock:
            self._items.clear()
            self._bytes = 0


SIMULATION_CACHE = SimulationCache()
"""The cache :class:`ExtendedRuns` uses by default."""

RemoteFn = Callable[[dict[str, Any]], dict[str, Any]]
"""Runs the ``extended_model_correlation`` task (:mod:`coach_rig_ros.tasks`) somewhere else,
e.g. ``lambda args: pool.call("extended_model_correlation", args)`` on a DDS worker pool."""


class ExtendedRuns:
    """Extended-model runs (proving ground or rig) correlated against one measured history.

    ``correlation(effects)`` runs ``TruthModel(spec, effects)`` in the setup (over the
    :class:`RunSetup`'s track, or on the rig playing the :class:`RigSetup`'s drive) and
    correlates the response against ``measured`` on the measured ``channels`` (default all;
    a channel with a data fault, :mod:`coach_rig_ros.signals.quality`, is left out). Results are
    memoised by the effects (the nominal run ``()`` included), so the adopted extension's
    re-run is not simulated twice; :attr:`n_runs` counts the correlations computed (each a
    simulation unless the :class:`SimulationCache` had it). With ``remote`` (and
    ``measured_bag``, which every worker must be able to read) the simulation and correlation
    run in the ``extended_model_correlation`` task instead -- the same code on the same
    arguments, and the result crosses as exact JSON, so the numbers are identical (every run
    uses one BLAS thread: the summation order of a multi-threaded BLAS depends on the thread
    count, which would differ between this process and a worker). Thread-safe.
    """

    def __init__(self, measured: TimeHistory, spec: ModelSpec, setup: Setup,
                 correlation_config: CorrelationConfig, *,
                 cache: SimulationCache | None = SIMULATION_CACHE,
                 remote: RemoteFn | None = None, measured_bag: str | Path | None = None,
                 progress: Callable[[int, tuple[Effect, ...]], None] | None = None,
                 channels: Sequence[str] | None = None) -> None:
        if remote is not None and measured_bag is None:
            raise PipelineError("remote runs need the measured bag's path")
        self.measured = measured
        self.channels = None if channels is None else tuple(channels)
        self.spec = spec
        self.setup = setup
        self.config = correlation_config
        self.cache = cache
        self.remote = remote
        self.measured_bag = None if measured_bag is None else str(measured_bag)
        self.progress = progress
        self._memo: dict[tuple[Effect, ...], CorrelationResult] = {}
        self._lock = threading.Lock()
        self.n_runs = 0
        self.run_seconds = 0.0

    def with_spec(self, spec: ModelSpec) -> ExtendedRuns:
        """Runs of another model ``spec`` (e.g. a finer mesh) in the same setup against the
        same measured history, sharing cache, remote function and progress callback."""
        return ExtendedRuns(self.measured, spec, self.setup, self.config, cache=self.cache,
                            remote=self.remote, measured_bag=self.measured_bag,
                            progress=self.progress, channels=self.channels)

    def in_setup(self, setup: Setup) -> ExtendedRuns:
        """Runs of the same model against the same measured history in another ``setup`` (e.g.
        a nuisance draw of this one), sharing the cache, the remote function and the progress
        callback."""
        return ExtendedRuns(self.measured, self.spec, setup, self.config, cache=self.cache,
                            remote=self.remote, measured_bag=self.measured_bag,
                            progress=self.progress, channels=self.channels)

    def without(self, channels: Sequence[str]) -> ExtendedRuns:
        """The same runs correlated on the measured channels except ``channels`` (e.g. those
        with an instrument fault); :class:`PipelineError` if none would be left."""
        drop = set(channels)
        kept = [n for n in (self.channels or self.measured.names) if n not in drop]
        if not kept:
            raise PipelineError(f"diagnosis: no measured channel of "
                                f"{self.measured_bag or self.measured.source} is left without "
                                f"{sorted(drop)}")
        return ExtendedRuns(self.measured, self.spec, self.setup, self.config, cache=self.cache,
                            remote=self.remote, measured_bag=self.measured_bag,
                            progress=self.progress, channels=kept)

    def simulate(self, effects: Sequence[Effect] = ()) -> TimeHistory:
        """The extended model's history in the setup (all catalog channels). Output-only
        effects (e.g. a rotated sensor, :func:`~coach_rig_ros.synth.truth.output_only`) are applied
        to the history of the run without them (cached), not simulated again."""
        from coach_rig_ros.synth.truth import TruthModel, apply_to_outputs, output_only

        outputs = tuple(e for e in effects if output_only(e))
        if outputs:   # e.g. rotated sensors: the run without them, the outputs changed after it
            return apply_to_outputs(self.simulate([e for e in effects if not output_only(e)]),
                                    outputs)
        key = (self.spec, self.setup.key(), tuple(effects))
        hit = self.cache.get(key) if self.cache is not None else None
        if hit is not None:
            return hit
        with blas_threads():   # the numbers of a run must not depend on who asked for it
            history = self.setup.run(TruthModel(self.spec, tuple(effects)))
        if self.cache is not None:
            self.cache.put(key, history)
        return history

    def task_args(self, effects: Sequence[Effect] = ()) -> dict[str, Any]:
        """Arguments of the ``extended_model_correlation`` task for ``effects``."""
        return {"model": dataclasses.asdict(self.spec), "setup": self.setup.to_dict(),
                "effects": [e.as_dict() for e in effects], "measured_bag": self.measured_bag,
                "correlation": self.config.to_dict(),
                "channels": None if self.channels is None else list(self.channels)}

    def _compute(self, key: tuple[Effect, ...]) -> CorrelationResult:
        if self.remote is not None:
            return CorrelationResult.from_dict(self.remote(self.task_args(key)))
        with blas_threads():   # one BLAS thread wherever it runs: bit-identical in any process
            return self._compute_here(key)

    def _compute_here(self, key: tuple[Effect, ...]) -> CorrelationResult:
        sim = self.simulate(key)
        names = self.measured.names if self.channels is None else self.channels
        missing = [n for n in names if n not in sim.names]
        if missing:
            raise PipelineError(f"diagnosis: the simulation lacks measured channels {missing}")
        if sim.n_samples != self.measured.n_samples:
            raise PipelineError(f"diagnosis: simulated {sim.n_samples} samples, measured "
                                f"{self.measured.n_samples} ({self.measured.source}); "
                                "pass the measured duration")
        return correlate(self.measured, sim, self.config, names)

    def correlation(self, effects: Sequence[Effect] = ()) -> CorrelationResult:
        key = tuple(effects)
        with self._lock:
            hit = self._memo.get(key)
        if hit is not None:
            return hit
        t0 = time.perf_counter()
        res = self._compute(key)
        with self._lock:
            self._memo[key] = res
            self.n_runs += 1
            self.run_seconds += time.perf_counter() - t0
            n = self.n_runs
        if self.progress is not None:
            self.progress(n, key)
        return res


__all__ = ["SIMULATION_CACHE", "ExtendedRuns", "RemoteFn", "SimulationCache"]
