"""The pipeline's pieces: the extensions, the plausibility rule, nesting of the extensions.

diagnose() end to end -- every family hidden, two magnitudes, the no-effect case, the gains --
is ``test_hidden_effects.py``; on a DDS pool, ``tests/ros/test_diagnose_pool.py``.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from coach_rig_ros.diagnosis.discrepancy import Cell
from coach_rig_ros.diagnosis.hypotheses import (
    EXTENSION_FAMILIES,
    accelerometer_triads,
    extensions,
    plausible_families,
    screened_families,
    suspect_triads,
)
from coach_rig_ros.diagnosis.runs import ExtendedRuns
from coach_rig_ros.diagnosis.setup import PipelineError, RunSetup
from coach_rig_ros.simulation import ModelSpec

SPEC = ModelSpec(element_length=1.0, cb_modes=60)


def test_extensions_and_plausibility_rule() -> None:
    names = [e.name for e in extensions(("damping", "joint"), ("rear_overhang", "roof"))]
    assert names == ["damping", "joint:rear_overhang", "joint:roof"]
    damping = extensions(("damping",))[0]
    e = damping.effect({"scale": 4.0})
    assert [e[r] for r in ("r1", "r2", "r3", "r4")] == pytest.approx([0.04] * 4)
    assert e["above"] == 0.1
    assert extensions(("damper",))[0].effect({"rebound": 0.5, "compression": 0.7})[
        "rebound"] == 0.5
    (modes,) = extensions(("modes",), cb_modes=60)
    (f,) = modes.factors
    assert (f.low, f.high, f.scale, f.integer, modes.nominal) == (60, 180, "log", True, (60.0,))
    assert modes.effect({"n_modes": 120.0})["n_modes"] == 120.0
    assert modes.effect({"n_modes": 120.0})["reduce_modes"] == 180.0   # the range's top
    assert [e.name for e in extensions(("sensor",))] == [f"sensor:{t}"
                                                         for t in accelerometer_triads()]
    (dov,) = extensions(("sensor",), sensor_locations=("ACDOV",))
    e = dov.effect({"rx": 15.0, "ry": 0.0, "rz": -2.0})
    assert (e["location"], e["rx"], e["rz"], e["dx"], dov.nominal) == ("ACDOV", 15.0, -2.0,
                                                                        0.0, (0.0, 0.0, 0.0))
    assert {"ACBNH", "ACDOV"} <= set(accelerometer_triads())  # ACBNHZ is simulated, unrecorded
    with pytest.raises(PipelineError, match="nowhere"):
        extensions(("joint",), ("nowhere",))
    with pytest.raises(PipelineError, match="ACXX"):
        extensions(("sensor",), sensor_locations=("ACXX",))
    with pytest.raises(PipelineError, match="gearbox"):
        extensions(("gearbox",))



def _cell(group: str, facet: str, band: str, verdict: str = "over") -> Cell:
    kind = "rigid" if band == "0-3 Hz" else "structural"
    return Cell(group, facet, band, kind, 4, 0.7, 0.1, 0.5, 0.9, 1.0, verdict)  # type: ignore


def _worst(name: str, ratio: float, band: str = "3-8 Hz") -> SimpleNamespace:
    return SimpleNamespace(name=name, band=band, log_ratio=float(np.log(ratio)))


def _picture(*worst: SimpleNamespace, findings: tuple[Cell, ...] = (),
             spread: float = 0.05, level: float = 0.0) -> SimpleNamespace:
    """A picture whose accelerations sit at ``level`` (ln) +- ``spread`` in every band, the
    worst channels at their ratios."""
    chans = [f"{t}{ax}" for t in accelerometer_triads() for ax in "XYZ"]
    bands = ["0-3 Hz", "3-8 Hz", "8-12 Hz", "12-20 Hz", "20-45 Hz"]
    rho = level + spread * np.random.default_rng(0).standard_normal((len(chans), len(bands)))
    for w in worst:
        if w.name in chans:
            rho[chans.index(w.name), bands.index(w.band)] = w.log_ratio
    return SimpleNamespace(findings=findings, worst=worst, threshold=1.5, channels=chans,
                           bands=bands, log_ratio=rho)


def test_plausibility_rule_follows_the_findings() -> None:
    def fams(*cells: Cell, worst: tuple[SimpleNamespace, ...] = ()) -> tuple[str, ...]:
        return plausible_families(_picture(*worst, findings=cells))  # type: ignore[arg-type]

    # no finding: every family is tried; sensor only with a suspect triad
    assert fams() == tuple(f for f in EXTENSION_FAMILIES if f != "sensor")
    assert fams(worst=(_worst("ACDOVZ", 2.7),)) == EXTENSION_FAMILIES
    assert fams(_cell("acc Z", "acc_direction", "8-12 Hz")) == ("damping", "mounts")
    assert fams(_cell("accelerations", "accelerations", "3-8 Hz")) == (
        "damping", "mounts", "joint")
    assert fams(_cell("strains", "strains", "20-45 Hz")) == ("damping", "modes", "joint")
    assert fams(_cell("strains", "strains", "12-20 Hz")) == (
        "damping", "modes", "joint", "payload")
    assert fams(_cell("damper strokes", "strokes", "0-3 Hz", "under")) == (
        "damping", "damper")
    assert fams(_cell("acc Y lower D", "acc_direction_level_section", "12-20 Hz")) == (
        "damping", "modes", "payload")
    assert fams(_cell("forces X", "forces_direction", "3-8 Hz")) == (
        "damping", "payload", "tyre_long")
    assert fams(_cell("forces X", "forces_direction", "3-8 Hz"),
                worst=(_worst("ACFNHY", 0.5),)) == ("damping", "payload", "tyre_long",
                                                    "sensor")


def test_with_the_budget_every_family_is_screened_whatever_the_picture() -> None:
    """The calibrated evidence tests every hypothesis against its own null (Bonferroni over
    all of them), so the picture no longer chooses: a finding in one group does not keep
    the longitudinal tyre out (the realistic suite's soft tyres, x 0.4, show no forces-X
    finding once the cells are window medians); the rig mode still drops road-only ones."""
    pic = _picture(findings=(_cell("acc Z", "acc_direction", "8-12 Hz"),))
    assert screened_families(pic, every=False) == ("damping", "mounts")  # type: ignore[arg-type]
    assert screened_families(pic, every=True) == EXTENSION_FAMILIES  # type: ignore[arg-type]
    assert screened_families(pic, "rig", every=True) == tuple(  # type: ignore[arg-type]
        f for f in EXTENSION_FAMILIES if f != "tyre_long")


def test_suspect_triads_are_single_channels_far_off() -> None:
    worst = (_worst("ACDOVZ", 2.66), _worst("TCX03_HB", 0.4), _worst("ACDOVY", 2.1),
             _worst("ACFNHX", 1.3), _worst("DDAHFZ", 3.0), _worst("ACFOVY", 0.6, "20-45 Hz"))
    # ACDOV once, in worst order; ACFNH within the threshold; a stroke is no triad
    assert suspect_triads(_picture(*worst)) == ("ACDOV", "ACFOV")  # type: ignore[arg-type]
    # a broad finding: every acceleration 5x over with a wide spread -- its extremes are not
    # outliers (the demo's banded damping: worst 19.9x in a band at 5.6x, spread 0.7 in ln)
    broad = _picture(_worst("ACFOHY", 19.9, "20-45 Hz"), _worst("ACBNVY", 16.2, "20-45 Hz"),
                     spread=0.7, level=float(np.log(5.6)))
    assert suspect_triads(broad) == ()  # type: ignore[arg-type]
    # one triad far off on top of a broad finding is still an outlier
    assert suspect_triads(_picture(_worst("ACDOVZ", 400.0, "20-45 Hz"), spread=0.7,
                                   level=float(np.log(5.6)))) == ("ACDOV",)  # type: ignore[arg-type]


@pytest.mark.slow
def test_nested_extensions_are_the_nominal_model_at_their_nominal_parameters() -> None:
    """The premise of the nested F-test: bit-identical responses (2 s runs); damping is the
    documented non-nested one."""
    runs = ExtendedRuns(None, SPEC, RunSetup(None, None, 2.0, "arguments"),  # type: ignore
                             None)  # type: ignore[arg-type]
    h0 = runs.simulate(())
    exts = extensions(("modes", "mounts", "joint", "damper", "payload", "tyre_long", "sensor"),
                      ("rear_overhang",), cb_modes=SPEC.cb_modes, sensor_locations=("ACDOV",))
    for e in exts:
        assert e.nominal is not None
        h = runs.simulate((e.effect(dict(zip(e.parameter_names, e.nominal, strict=True))),))
        assert np.array_equal(h.data, h0.data), e.name
    assert extensions(("damping",))[0].nominal is None


def test_banded_damping_refinement_rule() -> None:
    from coach_rig_ros.diagnosis.pipeline import _lacks_fit
    from coach_rig_ros.families.damping import BANDED as BANDED_DAMPING
    from coach_rig_ros.families.damping import banded_damping

    ext = banded_damping()
    assert ext.name == BANDED_DAMPING and ext.parameter_names == ("r1", "r2", "r3", "r4")
    e = ext.effect({"r1": 0.034, "r2": 0.092, "r3": 0.27, "r4": 0.211})   # thesis expression #2
    assert (e["r3"], e["above"]) == (0.27, 0.1) and e.family == "damping"

    def expl(name: str, rss: float) -> SimpleNamespace:
        return SimpleNamespace(cause_fit=SimpleNamespace(name=name, rss=rss, n=270))

    assert _lacks_fit(expl("damping", 5613.0), 1.0)            # the demo: RSS/n 20.8
    assert not _lacks_fit(expl("damping", 60.0), 1.0)          # at the noise level
    assert not _lacks_fit(expl("mounts", 5613.0), 1.0)         # only damping is refined
    assert not _lacks_fit(expl("damping", 5613.0), 0.0)        # 0 = never
    assert not _lacks_fit(SimpleNamespace(cause_fit=None), 1.0)


def test_rig_setup_resolution_and_round_trip(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from coach_rig_ros.bags import write_bag
    from coach_rig_ros.conditions import TestConditions
    from coach_rig_ros.diagnosis.setup import RigSetup, resolve_setup, setup_from_dict
    from coach_rig_ros.timehistory import TimeHistory

    drive = tmp_path / "drive"
    write_bag(drive, {"/rig/drive": TimeHistory(("FL_Z",), ("m",), 512.0, np.zeros((1024, 1)))})
    bag = tmp_path / "measured"
    meas = {"/measured/sensors": TimeHistory(("ACFNHZ",), ("g",), 512.0, np.zeros((512, 1)))}
    write_bag(bag, meas)
    with pytest.raises(PipelineError, match="rig mode needs the drive"):
        resolve_setup(bag, None, mode="rig")  # type: ignore[arg-type]
    s = resolve_setup(bag, None, mode="rig", drive=drive)  # type: ignore[arg-type]
    assert s == RigSetup(str(drive.resolve()), 2.0, "arguments") and s.mode == "rig"
    assert setup_from_dict(s.to_dict()) == s
    assert setup_from_dict(s.to_dict(), source="task").source == "task"
    pg = RunSetup("rough", 60.0, 8.0, "sidecar")
    assert setup_from_dict(pg.to_dict()) == pg and pg.mode == "vpg"
    with pytest.raises(PipelineError, match="mode must be one of"):
        setup_from_dict({"mode": "track", "duration_s": 1.0, "source": "x"})
    # the conditions travel with the measurement: in the bag's metadata
    rigm = tmp_path / "rigm"
    write_bag(rigm, meas, custom_data=TestConditions(
        mode="rig", drive=str(drive.resolve())).to_custom_data())
    got = resolve_setup(rigm, None, mode="rig")  # type: ignore[arg-type]
    assert got.drive == str(drive.resolve()) and "bag metadata" in got.source
    with pytest.raises(PipelineError, match="measured in rig mode, not vpg"):
        resolve_setup(rigm, None)  # type: ignore[arg-type]
    with pytest.raises(PipelineError, match="measured with drive"):
        resolve_setup(rigm, None, mode="rig", drive=tmp_path / "other")  # type: ignore[arg-type]
    assert plausible_families(_picture(), "rig") == tuple(  # type: ignore[arg-type]
        f for f in EXTENSION_FAMILIES if f not in ("sensor", "tyre_long"))


def test_a_nuisance_setup_round_trips_for_remote_runs() -> None:
    """The budget's ensemble members go to DDS workers as task arguments."""
    from coach_rig_ros.diagnosis.setup import NuisanceSetup, setup_from_dict
    from coach_rig_ros.synth.world import WorldConfig

    ns = NuisanceSetup(RunSetup("proving_ground", 40.0, 6.0, "arguments"), WorldConfig(), 7)
    back = setup_from_dict(ns.to_dict())
    assert back == ns and back.key() == ns.key() and back.mode == "vpg"
    draw = ns.draw()
    assert draw.element_length_factor == 1.0 and draw.road_seed is not None   # model's mesh
    with pytest.raises(PipelineError, match="cannot nest"):
        setup_from_dict({"mode": "nuisance", "base": ns.to_dict(), "world": {}, "seed": 1})


def test_proving_ground_conditions_from_metadata_test_log_and_arguments(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Metadata conditions, a lab's test log (relative drive path), arguments overriding
    fields, and bad logs named by file and key."""
    from coach_rig_ros.bags import write_bag
    from coach_rig_ros.conditions import TestConditions
    from coach_rig_ros.diagnosis.setup import resolve_setup
    from coach_rig_ros.timehistory import TimeHistory

    th = TimeHistory(("ACFNHZ",), ("g",), 512.0, np.zeros((2048, 1)))
    bag = tmp_path / "pg"
    write_bag(bag, {"/measured/sensors": th}, custom_data=TestConditions(
        track="rough", speed_kmh=45.0, duration_s=3.5).to_custom_data())
    s = resolve_setup(bag, th)
    assert (s.track, s.speed_kmh, s.duration_s) == ("rough", 45.0, 3.5)
    assert resolve_setup(bag, th, speed_kmh=30.0).speed_kmh == 30.0
    plain = tmp_path / "plain"
    write_bag(plain, {"/measured/sensors": th})
    s = resolve_setup(plain, th)           # nothing recorded: the bag's length, default road
    assert (s.track, s.speed_kmh, s.duration_s, s.source) == (None, None, 4.0, "arguments")
    log = tmp_path / "run7.yaml"
    log.write_text("mode: vpg\ntrack: rough\nspeed_kmh: 50\nduration_s: 2\n")
    s = resolve_setup(plain, th, test_log=log)
    assert (s.track, s.speed_kmh, s.duration_s, s.source) == ("rough", 50.0, 2.0, str(log))
    log.write_text("mode: vpg\nroad: rough\n")
    with pytest.raises(PipelineError, match=r"run7.yaml: unknown test-condition keys \['road'\]"):
        resolve_setup(plain, th, test_log=log)
    log.write_text("mode: vpg\nspeed_kmh: fast\n")
    with pytest.raises(PipelineError, match=r"run7\.yaml: speed_kmh must be a number"):
        resolve_setup(plain, th, test_log=log)


def test_a_rig_drive_must_fit_a_layout() -> None:
    from coach_rig_ros.simulation import SimulationError, build_simulator, drive_rig
    from coach_rig_ros.timehistory import TimeHistory

    sim = build_simulator(SPEC)
    with pytest.raises(SimulationError, match="no rig layout has exactly"):
        drive_rig(sim, TimeHistory(("FL_Z", "XX"), ("m", "m"), 512.0, np.zeros((8, 2))))
    from coach_rig_ros.rig.layout import load_layout

    lay = load_layout("10ch")
    units = tuple("N" if n == "FL_Z" else "m" for n in lay.names)
    with pytest.raises(SimulationError, match=r"FL_Z \[N\]"):
        drive_rig(sim, TimeHistory(lay.names, units, 512.0, np.zeros((8, lay.n_channels))))


def test_paired_extension_names_parameters_and_drops_members_at_rest() -> None:
    from coach_rig_ros.diagnosis.hypotheses import pair_partners
    from coach_rig_ros.families import PairedExtension

    damper, = extensions(("damper",))
    dov, = extensions(("sensor",), sensor_locations=("ACDOV",))
    pair = PairedExtension(damper, dov)
    assert pair.name == "damper+sensor:ACDOV"
    assert pair.parameter_names == ("damper.rebound", "damper.compression", "sensor:ACDOV.rx",
                                    "sensor:ACDOV.ry", "sensor:ACDOV.rz")
    assert pair.nominal == (1.0, 1.0, 0.0, 0.0, 0.0)
    p = dict(zip(pair.parameter_names, (0.5, 0.7, 15.0, 0.0, 0.0), strict=True))
    assert [e.family for e in pair.effects(p)] == ["damper", "sensor"]
    # the sensor at rest: the single damper run (same effects key, shared with its fit)
    rest = dict(p, **{"sensor:ACDOV.rx": 0.0})
    assert pair.effects(rest) == damper.effects({"rebound": 0.5, "compression": 0.7})
    assert pair.effects(dict(zip(pair.parameter_names, pair.nominal, strict=True))) == ()
    assert PairedExtension(extensions(("damping",))[0], dov).nominal is None
    # partners come from what the single leaves: a clean residual picture gives none, a
    # suspect triad gives sensor, findings give their plausible families minus the first's
    assert pair_partners(_picture(), damper, "vpg", (), 60) == ()  # type: ignore[arg-type]
    assert [e.name for e in pair_partners(_picture(_worst("ACDOVZ", 2.7)), damper, "vpg", (),
                                          60)] == ["sensor:ACDOV"]  # type: ignore[arg-type]
    strain = _picture(findings=(_cell("strains", "strains", "12-20 Hz"),))
    names = [e.name for e in pair_partners(strain, damper, "vpg", ("rear_overhang",), 60)]  # type: ignore[arg-type]
    assert names == ["damping", "joint:rear_overhang", "payload"]   # no modes: integer
    # nor modes as the first (a 30 s realistic-world bag with 170 hidden modes reached
    # 'modes+damping', and the joint LM refused the integer mode count)
    modes, = extensions(("modes",), cb_modes=60)
    assert pair_partners(strain, modes, "vpg", ("rear_overhang",), 60) == ()  # type: ignore[arg-type]


def test_runs_without_faulty_channels() -> None:
    """The runs correlated on the measured channels minus the faulty ones, carried to the
    workers' task arguments; nothing left is an error naming the bag."""
    from coach_rig_ros.analysis import load_correlation_config
    from coach_rig_ros.timehistory import TimeHistory

    m = TimeHistory(("A", "B", "C"), ("g",) * 3, 512.0, np.zeros((8, 3)), source="m.bag")
    runs = ExtendedRuns(m, SPEC, RunSetup(None, None, 2.0, "arguments"),
                        load_correlation_config(), measured_bag="m.bag")
    fewer = runs.without(["B"])
    assert fewer.channels == ("A", "C") and fewer.task_args()["channels"] == ["A", "C"]
    assert runs.task_args()["channels"] is None
    assert fewer.in_setup(runs.setup).channels == ("A", "C")
    with pytest.raises(PipelineError, match=r"m\.bag"):
        fewer.without(["A", "C"])
