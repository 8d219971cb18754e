"""An iteration run as a job with files: shared by ``coach-rig iterate`` and the iteration node.

:func:`run_job` drives :class:`~coach_rig_ros.iteration.rpc.RPCIteration` on any plant (the
offline core, or the rig + simulator nodes over DDS), checkpoints after the identification and
after every iteration (atomically; a killed run resumes from ``<out>/checkpoint`` with no
completed iteration lost; a resumed job may raise ``max_iterations`` or change ``target_tddi``,
any other changed setting is refused: :func:`resumed`) and writes, in ``out_dir``:

* ``drive/``     -- bag of the best drive signal (topic ``/rig/drive``, layout channels),
* ``response/``  -- bag of the plant's response to it (topic ``/coach/sensors``),
* ``iteration.json`` -- config, status and per-iteration history (TDDI, Drel, rms error, gain),
* ``convergence.png`` -- mean and max TDDI per iteration with the target line (and, with
  ``limit``, the reachable limit's mean floors as lines).

With ``limit=True`` the job also computes the reachable limit
(:func:`~coach_rig_ros.iteration.limit.reachable_limit`: the least-squares drive over the
job's final FRF through the linear model and the plant, and the nonlinear solve on the
plant) and writes it into ``iteration.json`` (key ``limit``).

Because both modes call the same function with the same target and config, graph mode and
offline mode give the same drive signal (the DDS transport is bit-exact).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros.bags import write_bag
from coach_rig_ros.channels import config_dir
from coach_rig_ros.config import ConfigError, build, load_section
from coach_rig_ros.formats.atomic import atomic_write
from coach_rig_ros.iteration.checkpoint import load_checkpoint, save_checkpoint
from coach_rig_ros.iteration.limit import ReachableLimit, reachable_limit
from coach_rig_ros.iteration.rpc import (
    IterationConfig,
    IterationResult,
    Plant,
    ProgressCallback,
    RPCIteration,
)
from coach_rig_ros.timehistory import TimeHistory

DRIVE_TOPIC = "/rig/drive"
RESPONSE_TOPIC = "/coach/sensors"


def deep_update(base: dict[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` merged in, nested mappings key by key (copies)."""
    out = copy.deepcopy(base)
    for k, v in overrides.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = deep_update(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_iteration_config(path: str | Path | None = None,
                          overrides: Mapping[str, Any] | None = None) -> IterationConfig:
    """``iteration:`` section of a YAML file (default bundled), with nested ``overrides``."""
    p = Path(path) if path else config_dir() / "iteration.yaml"
    section = deep_update(load_section(p, "iteration"), overrides or {})
    return build(IterationConfig, section, source=str(p), key="iteration")


def with_drive_units(config: IterationConfig, drive_units: tuple[str, ...]) -> IterationConfig:
    """``config`` with one noise RMS per drive when ``noise.rms`` is a single value and some
    drives are forces [N] (pairwise control): those get ``noise.force_rms``."""
    rms = config.noise.rms
    if len(rms) != 1 or "N" not in drive_units:
        return config
    per = tuple(config.noise.force_rms if u == "N" else rms[0] for u in drive_units)
    return dataclasses.replace(config, noise=dataclasses.replace(config.noise, rms=per))


STOPPING_KEYS = ("max_iterations", "target_tddi")
"""Settings a resumed job may change: they decide only when the iteration stops."""


def resumed(saved: IterationConfig, state: Any, requested: IterationConfig, source: str
            ) -> tuple[IterationConfig, Any]:
    """Config and state to resume a checkpoint with when ``requested`` is asked for.

    The checkpointed FRF, inverse and drive were made with ``saved``: any difference outside
    :data:`STOPPING_KEYS` raises :class:`ConfigError` naming the keys (start a new output
    directory, or ``resume=False``). The stopping criteria are taken from ``requested``; a
    run that had stopped at ``max_iterations`` or ``converged`` is reopened when the new
    criteria let it go on (more iterations allowed, or a stricter target not yet met).
    """
    a, b = saved.to_dict(), requested.to_dict()
    diff = sorted(k for k in set(a) | set(b) if k not in STOPPING_KEYS and a.get(k) != b.get(k))
    if diff:
        raise ConfigError(f"{source}: cannot resume: the checkpoint was made with other "
                          "iteration settings (" + "; ".join(
                              f"{k}: {a.get(k)!r} -> {b.get(k)!r}" for k in diff)
                          + "); use a new output directory")
    cfg = dataclasses.replace(saved, max_iterations=requested.max_iterations,
                              target_tddi=requested.target_tddi)
    more = state.next_iteration <= cfg.max_iterations
    unmet = not (state.best_mean_tddi <= cfg.target_tddi)
    if state.status in ("max_iterations", "converged") and more and unmet:
        state = dataclasses.replace(state, status="running")
    elif state.status == "running" and not unmet:
        state = dataclasses.replace(state, status="converged")
    return cfg, state


@dataclass(frozen=True)
class JobResult:
    result: IterationResult
    out_dir: Path
    resumed_from: int  # iterations already done when the job started (0 = fresh)
    stopped: bool = False  # stopped on request before the iteration finished (resumable)
    limit: ReachableLimit | None = None  # reachable limit (run_job(limit=True))


def run_job(plant: Plant, target: TimeHistory, config: IterationConfig, out_dir: str | Path,
            drive_names: tuple[str, ...], drive_units: tuple[str, ...], *,
            resume: bool = True, callback: ProgressCallback | None = None,
            after_step: Callable[[RPCIteration], None] | None = None,
            should_stop: Callable[[], bool] | None = None, limit: bool = False,
            limit_callback: Callable[[int, float], None] | None = None) -> JobResult:
    """Run (or resume) an iteration against ``target`` and write the job's files.

    ``should_stop()`` is asked after every iteration: when true the job ends there, writing the
    best drive so far; its checkpoint stays, so a later call resumes where it stopped.
    ``limit``: afterwards compute the reachable limit on ``plant`` with the final FRF
    (``limit_callback(run, mean_tddi)`` after each run of its nonlinear solve).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ck_dir = out / "checkpoint"
    if abs(target.sample_rate - config.sample_rate) > 1e-9 * config.sample_rate:
        raise ConfigError(f"iteration.sample_rate {config.sample_rate} Hz differs from the "
                          f"target's {target.sample_rate} Hz ({target.source})")
    if len(drive_names) != config.n_drives:
        raise ConfigError(f"iteration.n_drives {config.n_drives} but the rig layout has "
                          f"{len(drive_names)} drives")
    config = with_drive_units(config, drive_units)
    done_before = 0
    if resume and (ck_dir / "checkpoint.json").is_file():
        ck = load_checkpoint(ck_dir)
        cfg, state = resumed(ck.config, ck.state, config, str(ck_dir))
        it = RPCIteration(plant, target.data, cfg, state=state, callback=callback,
                          channels=target.names)
        done_before = ck.state.next_iteration
    else:
        it = RPCIteration(plant, target.data, config, callback=callback, channels=target.names)
    if it.state.frf is None:
        it.identify()
        save_checkpoint(ck_dir, it.config, it.state)
    stopped = False
    while not it.done:
        it.step()
        save_checkpoint(ck_dir, it.config, it.state)
        _write_history(out / "iteration.json", it)
        if after_step is not None:
            after_step(it)
        if not it.done and should_stop is not None and should_stop():
            stopped = True
            break
    res = it.result()
    lim = None
    if limit and not stopped:
        lim = reachable_limit(target.data, it.config, res.frf, plant=plant,
                              channels=target.names, callback=limit_callback)
    _write_history(out / "iteration.json", it, lim)
    start = target.start_time_ns
    write_bag(out / "drive", {DRIVE_TOPIC: TimeHistory(drive_names, drive_units,
                                                       target.sample_rate, res.drive, start)},
              overwrite=True, run_id="drive")
    write_bag(out / "response", {RESPONSE_TOPIC: TimeHistory(
        target.names, target.units, target.sample_rate, res.response, start)},
        overwrite=True, run_id="response")
    plot_convergence(it, out / "convergence.png", lim)
    return JobResult(res, out, done_before, stopped, lim)


def _write_history(path: Path, it: RPCIteration, limit: ReachableLimit | None = None) -> None:
    doc = {"status": it.state.status, "gain": it.state.gain,
           "best_mean_tddi": (it.state.best_mean_tddi
                              if math.isfinite(it.state.best_mean_tddi) else None),
           "config": it.config.to_dict(), "history": it.state.history.to_dict()}
    if limit is not None:
        doc["limit"] = limit.to_dict()
    with atomic_write(path, "w", encoding="utf-8") as f:
        f.write(json.dumps(doc, indent=1, allow_nan=False))


def plot_convergence(it: RPCIteration, path: Path, limit: ReachableLimit | None = None) -> None:
    """Mean and max TDDI per iteration, target and the thesis's 0.3 line (log y); with
    ``limit`` also its mean floors (linear least-squares drive, and the nonlinear optimum on
    the plant) as horizontal lines: the gap from the mean curve down to the nonlinear line is
    the iteration's, the gap below it the rig's."""
    from matplotlib.figure import Figure

    recs = it.state.history.records
    if not recs:
        return
    i = np.array([r.iteration for r in recs])
    mean = np.array([r.mean_tddi for r in recs])
    mx = np.array([r.max_tddi for r in recs])
    acc = np.array([r.accepted for r in recs])
    fig = Figure(figsize=(7, 4), dpi=110)
    ax = fig.add_subplot()
    ax.semilogy(i, mean, "o-", label="mean TDDI")
    ax.semilogy(i, mx, "s--", label="max TDDI")
    if (~acc).any():
        ax.semilogy(i[~acc], mean[~acc], "rx", ms=10, label="reverted (divergence guard)")
    ax.axhline(it.config.target_tddi, color="g", lw=1, label=f"target {it.config.target_tddi:g}")
    ax.axhline(0.3, color="k", lw=0.8, ls=":", label="0.3 (thesis limit)")
    if limit is not None:
        nl = limit.mean_nonlinear
        shown = [v for v in (*mean[np.isfinite(mean)], it.config.target_tddi, nl) if v and v > 0]
        bottom = min(shown) / 3.0 if shown else None
        lin = limit.mean_linear
        if bottom is not None and lin < bottom:  # e.g. a square rig: 0 up to rounding
            ax.axhline(bottom, color="tab:purple", lw=1.2, ls="-.",
                       label=f"reachable limit, linear (mean {lin:.3g}: below the axis)")
        else:
            ax.axhline(lin, color="tab:purple", lw=1.2, ls="-.",
                       label=f"reachable limit, linear (mean {lin:.3g})")
        if nl is not None:
            ax.axhline(nl, color="tab:red", lw=1.2, ls="--",
                       label=f"reachable limit, nonlinear plant (mean {nl:.3g}"
                             f"{'' if limit.converged else ', not converged'})")
        if bottom is not None:
            ax.set_ylim(bottom=bottom)
    ax.set_xlabel("iteration")
    ax.set_ylabel("TDDI [-]")
    ax.set_title(f"Drive iteration: {it.state.status}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_write(path, "wb") as f:
        fig.savefig(f, format="png")
