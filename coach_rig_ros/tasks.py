"""Independent evaluations a worker pool can run (DOE runs, sensitivities), by name.

A task is a plain function ``args (JSON-able dict) -> result (JSON-able dict)`` of the core
(no ROS); the worker node looks it up by name and runs it, the in-process path calls the same
function, so serial and pooled runs give identical numbers. Arrays travel as nested lists of
float64 (exact through JSON's repr round trip).

Tasks:

* ``simulate_band_energies``: drive the rig-mode coach (``ModelSpec`` fields in ``args["model"]``)
  with the spindle motion in bag ``args["spindle_bag"]``; returns the band energies
  [unit^2] of every sensor channel (bands x channels) and the channel names.
* ``extended_model_correlation``: one diagnosis run -- the coach (``args["model"]``) with the
  effects ``args["effects"]`` (``Effect.as_dict`` forms) in the setup ``args["setup"]``
  (``mode`` vpg: the proving ground's track, speed_kmh, duration_s; ``mode`` rig: the drive
  bag played into the rig, which the worker must be able to read), correlated against the
  measured bag ``args["measured_bag"]`` on its channels ``args["channels"]`` (None: all) with
  the correlation config ``args["correlation"]`` (``CorrelationConfig.to_dict``); returns
  ``CorrelationResult.to_dict()``. The worker keeps its recently read bags and simulated
  histories, so repeated runs on one bag and track are cheap.
  :class:`coach_rig_ros.diagnosis.pipeline.ExtendedRuns` builds the arguments.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from coach_rig_ros.errors import CoachRigError

Task = Callable[[dict[str, Any]], dict[str, Any]]


class TaskError(CoachRigError):
    """Unknown task or invalid task arguments."""


def simulate_band_energies(args: dict[str, Any]) -> dict[str, Any]:
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.signals.bands import DEFAULT_BANDS, band_energies
    from coach_rig_ros.signals.psd import PSDConfig, welch_psd
    from coach_rig_ros.simulation import ModelSpec, build_simulator, simulate

    try:
        spec = ModelSpec(**args.get("model", {}))
        spindle = read_bag(args["spindle_bag"])
    except (TypeError, KeyError) as exc:
        raise TaskError(f"simulate_band_energies: bad arguments ({exc})") from None
    out = simulate(build_simulator(spec), spindle)
    bands = tuple(tuple(b) for b in args.get("bands", DEFAULT_BANDS))
    psd = welch_psd(out.data, out.sample_rate, PSDConfig(segment_s=float(args.get(
        "segment_s", 4.0))))
    return {"names": list(out.names), "bands": [list(b) for b in bands],
            "energies": band_energies(psd, bands).tolist()}  # type: ignore[arg-type]


def extended_model_correlation(args: dict[str, Any]) -> dict[str, Any]:
    from coach_rig_ros.bags import read_bag_cached
    from coach_rig_ros.diagnosis.runs import ExtendedRuns
    from coach_rig_ros.diagnosis.setup import PipelineError, setup_from_dict
    from coach_rig_ros.families import effect_from_dict
    from coach_rig_ros.signals.correlation import CorrelationConfig
    from coach_rig_ros.simulation import ModelSpec

    try:
        spec = ModelSpec(**args["model"])
        setup = setup_from_dict(args["setup"], source="task")
        effects = tuple(effect_from_dict(e) for e in args.get("effects", []))
        path = str(args["measured_bag"])
        config = CorrelationConfig.from_dict(args["correlation"])
    except (TypeError, KeyError, PipelineError) as exc:
        raise TaskError(f"extended_model_correlation: bad arguments ({exc})") from None
    runs = ExtendedRuns(read_bag_cached(path), spec, setup, config,
                        channels=args.get("channels"))
    return runs.correlation(effects).to_dict()


TASKS: dict[str, Task] = {"simulate_band_energies": simulate_band_energies,
                          "extended_model_correlation": extended_model_correlation}


def run_task(name: str, args: dict[str, Any]) -> dict[str, Any]:
    """Run task ``name`` in this process."""
    try:
        task = TASKS[name]
    except KeyError:
        raise TaskError(f"unknown task {name!r}; tasks: {', '.join(sorted(TASKS))}") from None
    return task(args)
