"""Operational modal analysis of a bag: channel choice, excitation harmonics from the test
conditions, the EFDD cross-check, ``modal.json``.

The responses analysed are a bag's acceleration channels (every channel whose unit has the
dimension of acceleration, :mod:`~coach_rig_ros.formats.units`), converted to m/s^2 so that a
shape mixes no units. When the test conditions (:mod:`~coach_rig_ros.conditions`: bag
metadata, a test log, or arguments) name a proving-ground track, the periodic surfaces of that
track (washboards, pave) at the test speed give the excitation harmonics
(:class:`~coach_rig_ros.modal.oma.RoadSurfaces`, at the driven speed estimated from the
data) the selection must not take for modes.
Every identified mode is cross-checked by EFDD (:mod:`~coach_rig_ros.modal.fdd`) at its
frequency: two methods that agree are evidence the mode is the structure's.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros import config as cfgmod
from coach_rig_ros.channels import config_dir
from coach_rig_ros.conditions import TestConditions
from coach_rig_ros.formats.atomic import atomic_write
from coach_rig_ros.formats.units import UnitError, conversion_factor, lookup
from coach_rig_ros.modal.fdd import EFDDMode, efdd_mode, fdd_spectrum
from coach_rig_ros.modal.model import ModelModes, model_modes
from coach_rig_ros.modal.oma import (
    OMAConfig,
    OMAError,
    OMAResult,
    RoadSurfaces,
    condition,
    identify,
)
from coach_rig_ros.modal.pairing import Pairing
from coach_rig_ros.timehistory import TimeHistory

MODAL_JSON = "modal.json"


DEFAULT_MODAL_CONFIG = config_dir() / "modal.yaml"


def load_modal_config(path: str | Path | None = None) -> OMAConfig:
    """The ``oma:`` mapping of a YAML file (default: the bundled ``config/modal.yaml``)."""
    p = Path(path) if path is not None else DEFAULT_MODAL_CONFIG
    data = cfgmod.load_yaml(p)
    if not isinstance(data, dict) or not isinstance(data.get("oma", {}), dict):
        raise OMAError(f"{p}: expected a mapping with an 'oma:' mapping")
    unknown = sorted(set(data) - {"oma", "schema_version"})
    if unknown:
        raise OMAError(f"{p}: unknown top-level key(s) {unknown}; allowed: oma, schema_version")
    try:
        return OMAConfig.from_dict(data.get("oma") or {})
    except OMAError as exc:
        raise OMAError(f"{p}: {exc}") from None
    except TypeError as exc:
        raise OMAError(f"{p}: oma: {exc}") from None


def acceleration_channels(th: TimeHistory) -> list[str]:
    """The channels of ``th`` whose unit is an acceleration (unknown units are skipped)."""
    out = []
    for name, unit in zip(th.names, th.units, strict=True):
        try:
            if lookup(unit, name).dimension == "acceleration":
                out.append(name)
        except UnitError:
            continue
    return out


def road_surfaces(conditions: TestConditions | None, config: OMAConfig,
                  tracks_file: str | Path | None = None) -> RoadSurfaces | None:
    """The periodic surfaces of a proving-ground test's track at its nominal speed (None
    without a track)."""
    if conditions is None or conditions.mode != "vpg" or conditions.track is None:
        return None
    from coach_rig_ros.vehicle.road import DEFAULT_TRACKS_FILE, load_tracks

    track = load_tracks(tracks_file or DEFAULT_TRACKS_FILE).get(conditions.track)
    speed = conditions.speed_kmh or track.speed_kmh
    return RoadSurfaces(track.periodic_surfaces, speed / 3.6, config.road_speed_tolerance)


@dataclass(frozen=True, eq=False)
class BagModes:
    """A bag's OMA result and the EFDD cross-check per mode (None where EFDD found no bell)."""

    oma: OMAResult
    efdd: tuple[EFDDMode | None, ...]
    source: str

    def to_dict(self) -> dict[str, Any]:
        d = self.oma.to_dict()
        for m, e in zip(d["modes"], self.efdd, strict=True):
            m["efdd"] = None if e is None else {"frequency_hz": e.frequency_hz,
                                                "damping": e.damping}
        d["source"] = self.source
        return d

    def write(self, out_dir: str | Path, model: ModelModes | None = None,
              pairing: Pairing | None = None) -> Path:
        """``modal.json`` (with the test-analysis pairing when a model was given)."""
        d = self.to_dict()
        if model is not None and pairing is not None:
            d["pairing"] = pairing.to_dict(self.oma.modes, model)
        p = Path(out_dir) / MODAL_JSON
        with atomic_write(p, "w", encoding="utf-8") as fh:
            json.dump(d, fh, indent=1)
        return p


def bag_modes(th: TimeHistory, config: OMAConfig | None = None,
              conditions: TestConditions | None = None, channels: Sequence[str] | None = None,
              tracks_file: str | Path | None = None) -> BagModes:
    """OMA of the acceleration channels (or ``channels``) of ``th`` (module docstring)."""
    config = config or OMAConfig()
    names = list(channels) if channels else acceleration_channels(th)
    if not names:
        raise OMAError(f"{th.source or 'record'}: no acceleration channels to analyse "
                       f"(units {sorted(set(th.units))})")
    missing = [c for c in names if c not in th.names]
    if missing:
        raise OMAError(f"{th.source or 'record'}: no channels {missing}")
    sel = th.select(names)
    scale = np.array([conversion_factor(u, "m/s^2", c) for c, u in
                      zip(sel.names, sel.units, strict=True)])
    data = sel.data * scale[None, :]
    res = identify(data, th.sample_rate, names, config,
                   road=road_surfaces(conditions, config, tracks_file))
    y, rate = condition(data, th.sample_rate, config)
    spec = fdd_spectrum(y, rate, segment_s=min(16.0, y.shape[0] / rate / 4))
    efdd = tuple(efdd_mode(spec, m.frequency_hz) for m in res.modes)
    return BagModes(res, efdd, th.source)


def model_modes_for(bm: BagModes, conditions: TestConditions | None, spec: Any,
                    speed_kmh: float | None = None, effects: Sequence[Any] = ()) -> ModelModes:
    """The model's modes at the bag's OMA channels for its test: on the tyres at the driven
    speed (``speed_kmh``, else the speed fitted to the road's orders, else the test's, else
    the default track's) for a proving-ground test, with the spindles held for a rig test.
    Shapes are in m/s^2 per channel like the OMA's, so the MAC compares like with like.
    ``effects``: model extensions (:mod:`coach_rig_ros.families`; tyre effects included, those
    acting on the outputs only -- a rotated sensor, a clipped channel -- left out: they do not
    change the coach's modes)."""
    from coach_rig_ros.families import as_effect
    from coach_rig_ros.synth.truth import apply_effects, output_only, truth_tyres
    from coach_rig_ros.vehicle.linearised import proving_ground_state_space, rig_state_space

    rig = conditions is not None and conditions.mode == "rig"
    effs = [e for e in map(as_effect, effects) if not output_only(e)]
    sim = apply_effects(spec, effs, mode="rig" if rig else "road")
    sensors = sim.sensors
    assert sensors is not None  # build_simulator gives every catalog channel
    specs = {sp.name: (i, sp) for i, sp in enumerate(sensors.specs)}
    names = list(bm.oma.channels)
    missing = [c for c in names if c not in specs or specs[c][1].quantity != "acceleration"]
    if missing:
        raise OMAError(f"{bm.source}: channels {missing} are not accelerometers of the model's "
                       f"channel catalog: no model shapes for them")
    rows = [specs[c][0] for c in names]
    scale = np.array([conversion_factor(specs[c][1].unit, "m/s^2", c) for c in names])
    ca = sensors.Ca[rows] * scale[:, None]
    if rig:
        model = rig_state_space(sim.static)
    else:
        if speed_kmh is None and bm.oma.road_speed_mps is not None:
            speed_kmh = 3.6 * bm.oma.road_speed_mps
        if speed_kmh is None:
            speed_kmh = conditions.speed_kmh if conditions is not None else None
        if speed_kmh is None:
            from coach_rig_ros.vehicle.road import load_tracks

            speed_kmh = load_tracks().get(
                conditions.track if conditions is not None else None).speed_kmh
        model = proving_ground_state_space(sim, speed_kmh,
                                           truth_tyres(effs) if effs else None)
    cfg = bm.oma.config
    return model_modes(model, sim.assembly, ca, names, cfg.fmin_hz, cfg.fmax_hz)


def modes_table(bm: BagModes) -> str:
    """Plain-text table of the modes and harmonics (the CLI's output)."""
    lines = [f"{len(bm.oma.modes)} mode(s) of {len(bm.oma.channels)} acceleration channels, "
             f"{bm.oma.duration_s:.1f} s at {bm.oma.analysis_rate_hz:g} Hz "
             f"({bm.oma.block_rows} block rows, orders {bm.oma.config.min_order}.."
             f"{bm.oma.config.max_order})",
             "   f [Hz]    +-1s   zeta [%]   +-1s   MPC  orders  segs | EFDD f [Hz] zeta [%]"]
    for m, e in zip(bm.oma.modes, bm.efdd, strict=True):
        ef = "      -        -" if e is None else f"{e.frequency_hz:10.3f} {100 * e.damping:8.2f}"
        lines.append(f"{m.frequency_hz:9.3f} {m.frequency_std_hz:7.3f} {100 * m.damping:9.2f} "
                     f"{100 * m.damping_std:7.2f} {m.mpc:5.2f} {m.orders:6d} "
                     f"{m.segments_found:5d} | {ef}")
    if bm.oma.road_speed_mps is not None:
        lines.append(f"driven speed from the road's orders: {3.6 * bm.oma.road_speed_mps:.1f} "
                     f"km/h")
    for h in bm.oma.harmonics:
        lines.append(f"harmonic {h.frequency_hz:8.3f} Hz (zeta {100 * h.damping:.2f} %): "
                     f"{h.harmonic}")
    return "\n".join(lines)


def pairing_table(pairing: Pairing, bm: BagModes, model: ModelModes) -> str:
    """Plain-text test-analysis table (the CLI's output with ``--model``)."""
    test = bm.oma.modes
    lines = [f"test-analysis pairing (MAC >= {pairing.mac_min:g}, frequencies within "
             f"{100 * pairing.window:g} %): {len(pairing.pairs)} pair(s)",
             "  test f [Hz]  model f [Hz]  df [%]  zeta test/model [%]   MAC  model mode"]
    for p in pairing.pairs:
        lines.append(f"  {test[p.test].frequency_hz:10.3f}  {model.frequency_hz[p.model]:12.3f}"
                     f"  {100 * p.frequency_error:+6.2f}  {100 * test[p.test].damping:8.2f} / "
                     f"{100 * model.damping[p.model]:5.2f}  {p.mac:5.2f}  "
                     f"{model.dominant_group(p.model)}")
    if pairing.unpaired_test:
        lines.append("test modes without a model partner: " + ", ".join(
            f"{test[i].frequency_hz:.2f}" for i in pairing.unpaired_test) + " Hz")
    if pairing.unseen_model:
        lines.append(f"model modes carrying >= {100 * pairing.seen_share:g} % of the response "
                     "the test did not find: " + ", ".join(
                         f"{model.frequency_hz[j]:.2f}" for j in pairing.unseen_model) + " Hz")
    return "\n".join(lines)


__all__ = ["DEFAULT_MODAL_CONFIG", "MODAL_JSON", "BagModes", "acceleration_channels",
           "bag_modes", "load_modal_config", "model_modes_for", "modes_table",
           "pairing_table", "road_surfaces"]
