r"""The flex body of a body-in-white model: :func:`build_flex_body`, :class:`FlexBuild`.

Outputs (with ``Ψ* = W N``): point modes = rows of ``Ψ*`` at the points' nodes; gauge strain
modes = :func:`coach_rig_ros.structure.beam.strain_operator` rows times the gauge element's
rows of ``Ψ*``; gravity modes ``G_d = Ψ*ᵀ M r_d`` for unit translation fields ``r_d``
(computed in CB coordinates by :class:`~.ladder.CBLadder`).

A body is looked up in the cache (:mod:`.cache`) first, then cut from the model's cached
:class:`~.ladder.CBLadder` (:func:`~.ladder.truncate`), else reduced anew
(:func:`~.reduction.reduce`); the order in detail: :func:`build_flex_body`.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros.structure.beam import element_dofs, strain_operator
from coach_rig_ros.structure.bodyinwhite import BodyModel
from coach_rig_ros.structure.craig_bampton.cache import (
    _digest,
    _ladder_lock,
    _read_npz,
    _write_npz,
    default_cache_dir,
)
from coach_rig_ros.structure.craig_bampton.ladder import CBLadder
from coach_rig_ros.structure.craig_bampton.reduction import (
    CBOptions,
    CBReduction,
    CraigBamptonError,
    reduce,
)
from coach_rig_ros.structure.flexbody import FlexBody
from coach_rig_ros.structure.threads import blas_threads

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FlexBuild:
    """A :class:`FlexBody` with build diagnostics.

    Attributes:
        flex: the body.
        cache_hit: read from the body's own cache file.
        cache_file: the file it was read from or written to (the :class:`CBLadder` file for a
            body cut from a larger reduction); None without the cache.
        seconds: build time in this call (0 for the body's own cache file).
        n_fixed_modes, fixed_interface_hz: the body's fixed-interface modes.
        n_dropped: dependent directions filtered out; point_snap_m: sensor point snap distances.
        solved: this call ran a new eigen-solution (sparse LU + Lanczos); False for a cache
            hit and for a body cut from a cached reduction.
        truncated_from: ``N`` when the body was cut from an ``N > n_fixed_modes``-mode
            reduction (:func:`truncate`), None for a direct reduction.
    """

    flex: FlexBody
    cache_hit: bool
    cache_file: Path | None
    seconds: float
    n_fixed_modes: int
    fixed_interface_hz: np.ndarray
    n_dropped: int
    point_snap_m: np.ndarray
    solved: bool = False
    truncated_from: int | None = None


def _gauge_operators(model: BodyModel) -> tuple[np.ndarray, np.ndarray]:
    if not model.gauges:
        return np.zeros((0, 12)), np.zeros((0, 12), dtype=np.int64)
    el = np.array([g.element for g in model.gauges])
    S = strain_operator(model.xyz, model.beams, el, np.array([g.xi for g in model.gauges]),
                        np.array([g.fibre_yz for g in model.gauges]),
                        shear=model.config.shear_deformation)
    return S, element_dofs(model.beams.conn[el])


def _save(path: Path, fb: FlexBuild) -> None:
    f = fb.flex
    meta = {"key": f.config_hash, "n_rigid": f.n_rigid, "point_names": list(f.point_names),
            "gauge_names": list(f.gauge_names), "mass": f.mass, "n_fe_dof": f.n_fe_dof,
            "n_fixed_modes": fb.n_fixed_modes, "n_dropped": fb.n_dropped,
            "n_interface": f.n_interface}
    _write_npz(path, {
        "frequencies_hz": f.frequencies_hz, "point_xyz": f.point_xyz,
        "point_modes": f.point_modes, "gauge_strain_modes": f.gauge_strain_modes,
        "gravity_modes": f.gravity_modes, "cog": f.cog, "inertia": f.inertia,
        "fixed_interface_hz": fb.fixed_interface_hz, "point_snap_m": fb.point_snap_m}, meta)


def _load(path: Path, key: str) -> FlexBuild | None:
    """Cached build, or None if missing; corrupt or mismatching files are reported and ignored."""
    if not path.exists():
        return None
    try:
        arrays, meta = _read_npz(path, key)
        flex = FlexBody(
            frequencies_hz=arrays["frequencies_hz"], n_rigid=int(meta["n_rigid"]),
            point_names=tuple(meta["point_names"]), point_xyz=arrays["point_xyz"],
            point_modes=arrays["point_modes"], gauge_names=tuple(meta["gauge_names"]),
            gauge_strain_modes=arrays["gauge_strain_modes"],
            gravity_modes=arrays["gravity_modes"], mass=float(meta["mass"]),
            cog=arrays["cog"], inertia=arrays["inertia"], n_fe_dof=int(meta["n_fe_dof"]),
            config_hash=key, n_interface=int(meta["n_interface"]))
    except Exception as exc:
        log.warning("flex-body cache %s is corrupt (%s); rebuilding", path, exc)
        return None
    return FlexBuild(flex=flex, cache_hit=True, cache_file=path, seconds=0.0,
                     n_fixed_modes=int(meta["n_fixed_modes"]),
                     fixed_interface_hz=arrays["fixed_interface_hz"],
                     n_dropped=int(meta["n_dropped"]), point_snap_m=arrays["point_snap_m"])


def _load_ladder(path: Path, key: str) -> CBLadder | None:
    """The cached ladder, or None (missing; a corrupt one is reported and ignored)."""
    if not path.exists():
        return None
    try:
        arrays, _meta = _read_npz(path, key)
        return CBLadder(**{f.name: arrays[f.name] for f in dataclasses.fields(CBLadder)})
    except Exception as exc:
        log.warning("reduction cache %s is corrupt (%s); ignoring it", path, exc)
        return None


def build_flex_body(model: BodyModel, options: CBOptions | None = None,
                    sensor_points: Mapping[str, Any] | None = None,
                    cache_dir: str | Path | None = None, use_cache: bool = True,
                    reduce_modes: int = 0) -> FlexBuild:
    """Reduce ``model`` to a :class:`FlexBody` with the attachment points as interface nodes.

    Look-up order (with the cache): the body's own file (key: every input); else the model's
    :class:`CBLadder` file (key: every input but the mode count) when it holds at least the
    requested modes with a separated cut -- the body is then cut from it (:func:`truncate`,
    ``truncated_from`` set; not written as the body's own file, which holds direct reductions
    only); else a new eigen-solution, which replaces the ladder when it has more modes.

    Args:
        model: body-in-white FE model (its attachment points become the CB interface, 6 dof
            each, listed first in ``point_names``).
        options: CB settings (default: 170 fixed-interface modes).
        sensor_points: extra output points ``name -> (x, y, z)`` [m], snapped to the nearest
            node (``FlexBuild.point_snap_m`` holds the snap distances).
        cache_dir: cache directory (default :func:`default_cache_dir`); ``use_cache=False``
            neither reads nor writes it.
        reduce_modes: fixed-interface modes to solve for when a new eigen-solution is needed
            (0 or fewer than ``options.n_modes``: that count; ignored with ``cutoff_hz``). A
            caller about to build several counts of one model (the diagnosis's mode ladder, the
            mode study) passes the largest, so one eigen-solution serves them all.
    """
    opts = options or CBOptions()  # checked when made (CraigBamptonError)
    sensors = dict(sensor_points or {})
    dup = set(sensors) & set(model.point_names)
    if dup:
        raise CraigBamptonError(f"sensor point {sorted(dup)[0]!r} clashes with an attachment "
                                "point name")
    names = list(model.point_names) + list(sensors)
    nodes = list(model.point_nodes)
    snap = [0.0] * len(model.point_names)
    for p in sensors.values():
        nd, d = model.nearest_node(p)
        nodes.append(nd)
        snap.append(d)
    nodes_a = np.asarray(nodes, dtype=np.int64)
    S, gdofs = _gauge_operators(model)
    K, M = model.K.tocsr(), model.M.tocsr()
    inputs = [K.data, K.indices, K.indptr, M.data, M.indices, M.indptr, model.xyz,
              model.point_nodes, names, nodes_a, S, gdofs, [g.name for g in model.gauges]]
    base = _digest(inputs)
    key = _digest([base, repr(opts)])
    ladder_opts = {k: v for k, v in dataclasses.asdict(opts).items()  # all but the count
                   if k not in ("n_modes", "cutoff_hz")}
    ladder_key = _digest(["ladder", base, repr(sorted(ladder_opts.items()))])
    cdir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = cdir / f"flexbody-{key[:32]}.npz"
    ladder_path = cdir / f"cbladder-{ladder_key[:32]}.npz"
    if use_cache:
        hit = _load(path, key)
        if hit is not None:
            return hit
    t0 = time.perf_counter()
    boundary = (6 * np.asarray(model.point_nodes)[:, None] + np.arange(6)).ravel()

    def solve(n_modes: int) -> tuple[CBLadder, CBReduction]:
        red = reduce(K, M, boundary, model.xyz, dataclasses.replace(opts, n_modes=n_modes))
        with blas_threads():
            return CBLadder.of(red, M, nodes_a, S, gdofs), red

    def body(ladder: CBLadder, n: int, red: CBReduction | None) -> FlexBuild:
        """The n-mode body of ``ladder`` (``red``: its reduction when solved in this call)."""
        with blas_threads():
            if red is not None and red.Phi.shape[1] == n:
                N, f, n_rigid, n_dropped = red.N, red.frequencies_hz, red.n_rigid, red.n_dropped
            else:
                N, f, n_rigid, n_dropped = ladder.modes(n, model.xyz, opts)
            point_modes, gauge_modes, grav = ladder.outputs(N)
        flex = FlexBody(frequencies_hz=f, n_rigid=n_rigid, point_names=tuple(names),
                        point_xyz=model.xyz[nodes_a].copy(), point_modes=point_modes,
                        gauge_names=tuple(g.name for g in model.gauges),
                        gauge_strain_modes=gauge_modes, gravity_modes=grav, mass=model.mass,
                        cog=model.cog.copy(), inertia=model.inertia.copy(),
                        n_fe_dof=model.n_dof, config_hash=key,
                        n_interface=len(model.point_names))
        cut = n < ladder.n_modes
        fb = FlexBuild(flex=flex, cache_hit=False,
                       cache_file=(ladder_path if cut else path) if use_cache else None,
                       seconds=time.perf_counter() - t0, n_fixed_modes=n,
                       fixed_interface_hz=ladder.fixed_hz[:n].copy(), n_dropped=n_dropped,
                       point_snap_m=np.asarray(snap), solved=red is not None,
                       truncated_from=ladder.n_modes if cut else None)
        if use_cache and not cut:
            try:
                _save(path, fb)
            except OSError as exc:
                log.warning("cannot write flex-body cache %s: %s", path, exc)
        if cut:
            log.info("flex body: %d fixed-interface modes cut from the %d-mode reduction "
                     "(%.2f s)", n, ladder.n_modes, fb.seconds)
        return fb

    def build() -> FlexBuild:
        old = _load_ladder(ladder_path, ladder_key) if use_cache else None
        if old is not None and (n := old.count(opts)) is not None:
            return body(old, n, None)
        want = opts.n_modes
        if opts.cutoff_hz is None and (old is None or old.n_modes < opts.n_modes):
            want = max(opts.n_modes, reduce_modes)  # else: the old ladder's cut splits a cluster
        ladder, red = solve(want)
        if use_cache and (old is None or ladder.n_modes > old.n_modes):
            try:
                _write_npz(ladder_path, ladder.arrays(),
                           {"key": ladder_key, "n_modes": ladder.n_modes})
            except OSError as exc:
                log.warning("cannot write reduction cache %s: %s", ladder_path, exc)
        if want == opts.n_modes:  # solved as asked (by cut-off, or capped at n_i - 2 modes)
            return body(ladder, ladder.n_modes, red)
        n = ladder.count(opts)
        if n is None:  # the cut at the asked count splits a cluster: solve for it directly
            ladder, red = solve(opts.n_modes)
            n = ladder.n_modes
        return body(ladder, n, red)

    if not use_cache:
        return build()
    with _ladder_lock(ladder_path.with_suffix(".lock"), ladder_key):
        return build()


def flex_body(model: BodyModel, options: CBOptions | None = None,
              sensor_points: Mapping[str, Any] | None = None,
              cache_dir: str | Path | None = None, use_cache: bool = True,
              reduce_modes: int = 0) -> FlexBody:
    """:func:`build_flex_body` returning only the :class:`FlexBody`."""
    return build_flex_body(model, options, sensor_points, cache_dir, use_cache,
                           reduce_modes).flex
