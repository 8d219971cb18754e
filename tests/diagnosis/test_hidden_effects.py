"""The closed-world hidden-effect suite: every extension family hidden in synthesized
proving-ground data at two magnitudes, different seeds, plus a no-effect case.

The closed world (``fidelity="exact"``, and the diagnosis without the model-form budget,
``budget.members: 0``): the measured bag is the model's own output plus one effect, on the VPG
road itself. That proves the fitting machinery (the fits recover the hidden parameters), not
the diagnosis on data the model did not make -- that is ``test_open_world.py``.

For each case ``diagnose`` runs as the CLI does -- plausible families from the discrepancy
picture, screening, fits, selection -- on the small coach (element 1 m, 60 modes) over 8 s of
the default track, and the suite asserts on its ``diagnosis.json`` dict:

* the named cause is the hidden family, with the right region for ``joint``; the no-effect
  case gives ``none``;
* every fitted parameter lies within :data:`TOLERANCE` (relative) of the truth -- sensor
  angles, whose truth may be 0, within :data:`ANGLE_TOLERANCE_DEG`. The truth lies inside each
  extension (the effects' fixed parameters equal the extensions'), so what is left is the
  sensor noise's scatter; measured errors are below 2 % and 0.1 deg (table in the closing
  note of issue 7), the tolerances document the margin;
* the gain is real: mean TDDI of the targets (the 32 recorded accelerations) and the median
  :math:`|\\ln D_{rel}|` of the non-targets (strains, strokes, spindle forces) both improve by
  at least 30 % relative -- the numbers as the analyzer computes them, asserted. A rotated
  accelerometer (``sensor``) changes its own three target channels only: its non-targets are
  asserted unchanged (the adopted extension is the nominal run with rotated readings).

Two cases are measured **on the rig** (``mode="rig"``): the truth coach driven by a
random-phase noise drive through the 10-channel rig, diagnosed with every simulation playing
the same drive.

One case hides **two** effects at once (worn dampers and a rotated accelerometer) and
requires the two-family extension ``damper+sensor:ACDOV`` with both sets of parameters.

The 20 diagnoses run in two spawned processes (the CI machine has two cores); each keeps the
simulation cache of its own diagnoses, so the screening runs (which do not depend on the
measured data) are simulated once per process.
"""

from __future__ import annotations

import json
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple

import pytest

pytestmark = pytest.mark.slow

DURATION_S = 8.0
TOLERANCE = 0.10
ANGLE_TOLERANCE_DEG = 1.5
MIN_GAIN = 0.30


class Case(NamedTuple):
    id: str
    effect: str | None          # synthesizer --effect text(s), ';'-separated; None = nominal
    cause: str                  # expected hypothesis name
    truth: dict[str, float]     # expected fitted parameters
    seed: int
    mode: str = "vpg"           # vpg: proving ground; rig: measured on the rig (noise drive)


CASES = (
    Case("damping-2.5pc", "damping:r1=0.025,r2=0.025,r3=0.025,r4=0.025", "damping",
         {"scale": 2.5}, 31),
    Case("damping-6pc", "damping:r1=0.06,r2=0.06,r3=0.06,r4=0.06", "damping",
         {"scale": 6.0}, 32),
    Case("mounts-soft", "mounts:scale=0.5", "mounts", {"scale": 0.5}, 33),
    Case("mounts-stiff", "mounts:scale=2.0", "mounts", {"scale": 2.0}, 34),
    Case("joint-rear-overhang", "joint:region=rear_overhang,scale=0.4",
         "joint:rear_overhang", {"scale": 0.4}, 35),
    Case("joint-door-portals", "joint:region=right_door_portals,scale=0.25",
         "joint:right_door_portals", {"scale": 0.25}, 36),
    Case("damper-worn", "damper:rebound=0.5,compression=0.7", "damper",
         {"rebound": 0.5, "compression": 0.7}, 37),
    Case("damper-hard", "damper:rebound=1.6,compression=1.3", "damper",
         {"rebound": 1.6, "compression": 1.3}, 38),
    Case("payload-2000kg", "payload:mass_kg=2000", "payload", {"mass_kg": 2000.0}, 39),
    Case("payload-800kg", "payload:mass_kg=800", "payload", {"mass_kg": 800.0}, 40),
    Case("tyre-long-soft", "tyre_long:stiffness_scale=0.4,relaxation_scale=1", "tyre_long",
         {"stiffness_scale": 0.4}, 41),
    Case("tyre-long-stiff", "tyre_long:stiffness_scale=2.5,relaxation_scale=1", "tyre_long",
         {"stiffness_scale": 2.5}, 42),
    Case("modes-100", "modes:n_modes=100", "modes", {"n_modes": 100.0}, 44),
    Case("modes-170", "modes:n_modes=170", "modes", {"n_modes": 170.0}, 45),
    Case("sensor-rx15-DOV", "sensor:location=ACDOV,rx=15,ry=0,rz=0", "sensor:ACDOV",
         {"rx": 15.0, "ry": 0.0, "rz": 0.0}, 46),
    Case("sensor-ry-10-rz6-FNH", "sensor:location=ACFNH,rx=0,ry=-10,rz=6", "sensor:ACFNH",
         {"rx": 0.0, "ry": -10.0, "rz": 6.0}, 47),
    Case("no-effect", None, "none", {}, 43),
    Case("damper-worn+sensor-rx15-DOV",
         "damper:rebound=0.5,compression=0.7;sensor:location=ACDOV,rx=15,ry=0,rz=0",
         "damper+sensor:ACDOV", {"damper.rebound": 0.5, "damper.compression": 0.7,
                                 "sensor:ACDOV.rx": 15.0, "sensor:ACDOV.ry": 0.0,
                                 "sensor:ACDOV.rz": 0.0}, 50),
    Case("rig-damper-worn", "damper:rebound=0.5,compression=0.7", "damper",
         {"rebound": 0.5, "compression": 0.7}, 48, mode="rig"),
    Case("rig-joint-rear-overhang", "joint:region=rear_overhang,scale=0.4",
         "joint:rear_overhang", {"scale": 0.4}, 49, mode="rig"),
)
OUTPUT_ONLY = {"sensor"}
"""Families acting on the recorded outputs alone: the run, hence every non-target channel, is
the nominal one -- there is nothing to gain there, and the test asserts it is unchanged."""


def tolerance(parameter: str, truth: float) -> float:
    """Sensor angles (truth may be 0): :data:`ANGLE_TOLERANCE_DEG`; else relative."""
    if parameter.split(".")[-1] in ("rx", "ry", "rz"):
        return ANGLE_TOLERANCE_DEG
    return TOLERANCE * abs(truth)


def rig_noise_drive(path: Path, duration_s: float = DURATION_S) -> Path:
    """A rig measurement's drive: pink random-phase multisine on the 10 actuators of
    the 10-channel layout (0.5-40 Hz; 1.5 mm rms vertical, 0.5 mm fore-aft/lateral), as a lab
    plays for a model-validation run."""
    from coach_rig_ros.bags import write_bag
    from coach_rig_ros.iteration.noise import NoiseConfig, noise_drive
    from coach_rig_ros.rig.layout import load_layout
    from coach_rig_ros.timehistory import TimeHistory

    lay = load_layout("10ch")
    rms = tuple(1.5e-3 if n.endswith("Z") else 0.5e-3 for n in lay.names)
    u = noise_drive(NoiseConfig(duration=duration_s, band=(0.5, 40.0), rms=rms, seed=3,
                                fade=0.5), lay.n_channels, 512.0)
    write_bag(path, {"/rig/drive": TimeHistory(lay.names, ("m",) * lay.n_channels, 512.0, u)})
    return path


def run_case(case: Case, root: str) -> dict[str, Any]:
    """Synthesize the case's measured bag and diagnose it (in a worker process) with its truth
    file deleted: the test conditions travel in the bag's metadata, the answer is only for
    scoring. The no-effect case is also diagnosed with the truth file present first
    (``with_truth_file``), to show the answer is the same."""
    from coach_rig_ros.diagnosis.pipeline import diagnose
    from coach_rig_ros.simulation import ModelSpec
    from coach_rig_ros.synth.synthesize import synthesize, truth_path

    spec = ModelSpec(element_length=1.0, cb_modes=60, cache_dir=str(Path(root) / "cb"))
    drive = rig_noise_drive(Path(root) / f"{case.id}-drive") if case.mode == "rig" else None
    bag = synthesize(Path(root) / case.id, duration_s=DURATION_S, seed=case.seed,
                     model_spec=spec, effects=case.effect.split(";") if case.effect else [],
                     drive=drive, fidelity="exact")
    cfg = closed_world_config()
    before = (diagnose(bag, spec, cfg, mode=case.mode).to_dict() if case.id == "no-effect"
              else None)
    truth_path(bag).unlink()
    out = diagnose(bag, spec, cfg, mode=case.mode).to_dict()
    return out if before is None else {"without": out, "with_truth_file": before}


def closed_world_config() -> Any:
    """The bundled diagnosis config with noise-only weights (no model-form budget)."""
    import dataclasses

    from coach_rig_ros.diagnosis.budget import BudgetConfig
    from coach_rig_ros.diagnosis.config import load_diagnosis_config

    return dataclasses.replace(load_diagnosis_config(), budget=BudgetConfig(members=0))


@pytest.fixture(scope="module")
def diagnoses(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Any]]:
    root = str(tmp_path_factory.mktemp("hidden"))
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        # longest first (mode-count ladders rebuild the reduction per count; the pair runs
        # both stages), so neither process idles at the end
        order = sorted(CASES, key=lambda c: c.cause.split(":")[0] != "modes" and "+" not in c.cause)
        futures = {c.id: ex.submit(run_case, c, root) for c in order}
        out = {k: f.result() for k, f in futures.items()}
    both = out.pop("no-effect")
    out["no-effect"], out["no-effect/with-truth-file"] = both["without"], both["with_truth_file"]
    dump = os.environ.get("COACH_RIG_HIDDEN_DUMP")   # the README table is made from this
    if dump:
        Path(dump).write_text(json.dumps(out, indent=1))
    return out


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_the_hidden_effect_is_named_and_fitted(case: Case,
                                               diagnoses: dict[str, dict[str, Any]]) -> None:
    d = diagnoses[case.id]
    ranking = [(c["name"], c["criterion"]) for c in d["candidates"]]
    assert d["cause"] == case.cause, (d["reason"], ranking)
    assert set(d["parameters"]) == set(case.truth)
    for name, truth in case.truth.items():
        p = d["parameters"][name]
        tol = tolerance(name, truth)
        assert abs(p["value"] - truth) <= tol, (name, p, truth)
        assert p["std"] is not None and 0 < p["std"] < tol, (name, p)


@pytest.mark.parametrize("case", [c for c in CASES if c.effect],
                         ids=[c.id for c in CASES if c.effect])
def test_the_extension_gains_at_least_30_percent(case: Case,
                                                 diagnoses: dict[str, dict[str, Any]]) -> None:
    d = diagnoses[case.id]
    b, a = d["before"], d["after"]
    t_gain = (b["targets"]["mean_tddi"] - a["targets"]["mean_tddi"]) / \
        b["targets"]["mean_tddi"]
    nt_gain = (b["non_targets"]["median_abs_log_drel"]
               - a["non_targets"]["median_abs_log_drel"]) / \
        b["non_targets"]["median_abs_log_drel"]
    assert t_gain >= MIN_GAIN, (b["targets"], a["targets"])
    assert d["gain"]["targets"]["mean_tddi"] == pytest.approx(t_gain)
    if case.cause.split(":")[0] in OUTPUT_ONLY:   # a single output-only family
        assert a["non_targets"] == b["non_targets"]   # the same run: nothing moved
    else:
        assert nt_gain >= MIN_GAIN, (b["non_targets"], a["non_targets"])
        assert d["gain"]["non_targets"]["median_abs_log_drel"] == pytest.approx(nt_gain)
    assert a["targets"]["n_drel_in_band"] >= b["targets"]["n_drel_in_band"]


def test_no_effect_gives_none_and_keeps_the_model(diagnoses: dict[str, dict[str, Any]]
                                                   ) -> None:
    d = diagnoses["no-effect"]
    with_truth = diagnoses["no-effect/with-truth-file"]
    # the same answer with and without the synthesizer's truth file next to the bag
    assert {k: v for k, v in with_truth.items() if k != "cost"} == \
        {k: v for k, v in d.items() if k != "cost"}
    assert d["cause"] == "none" and d["parameters"] == {} and d["effect"] is None
    assert d["effects"] == []
    assert d["after"] == d["before"]
    assert d["evidence"]["findings"] == []


def test_screening_shares_runs_and_names_candidates(diagnoses: dict[str, dict[str, Any]]
                                                     ) -> None:
    """Every plausible hypothesis is a candidate; the screened-out ones say so."""
    d = diagnoses["joint-rear-overhang"]
    names = [c["name"] for c in d["candidates"]]
    assert "joint:right_door_portals" in names and "damping" in names
    methods = {c["name"]: c["method"] for c in d["candidates"] if c["name"] != "none"}
    assert methods["joint:rear_overhang"] == "lsq"
    assert sum(m == "screen" for m in methods.values()) == len(methods) - 2


def test_every_diagnosis_json_follows_the_schema(diagnoses: dict[str, dict[str, Any]]
                                                 ) -> None:
    import json

    from coach_rig_ros.diagnosis.pipeline import PipelineError, validate_diagnosis_dict

    for d in diagnoses.values():
        validate_diagnosis_dict(json.loads(json.dumps(d, allow_nan=False)))
        assert d["candidates"][0]["name"] == "none"
    with pytest.raises(PipelineError, match="cause"):
        validate_diagnosis_dict(dict(diagnoses["mounts-soft"], cause=3))


def test_damping_is_fitted_by_the_thesis_ccf_route(diagnoses: dict[str, dict[str, Any]]
                                                   ) -> None:
    """config/diagnosis.yaml routes damping through CCF + response surfaces (thesis 3.4)."""
    for case in ("damping-2.5pc", "damping-6pc"):
        cand = {c["name"]: c for c in diagnoses[case]["candidates"]}
        assert cand["damping"]["method"] == "ccf"


def test_the_demo_table_is_diagnosis_json(diagnoses: dict[str, dict[str, Any]]) -> None:
    """``make demo`` prints :func:`~coach_rig_ros.demo.before_after_table` of its
    diagnosis.json: every number in it is the dict's."""
    from coach_rig_ros.diagnosis.result import before_after_table

    d = diagnoses["damper-worn"]
    text = before_after_table(d)
    lines = text.splitlines()
    assert lines[0].startswith("cause: damper (rebound = ")
    rows = {tuple(c.strip() for c in line.strip("|").split("|")[:2]): line
            for line in lines if line.startswith(("| targets", "| non"))}
    assert len(rows) == 12
    for s, label in (("targets", "targets"), ("non_targets", "non-targets")):
        row = rows[(label, "mean TDDI")].strip("|").split("|")
        assert float(row[2]) == pytest.approx(d["before"][s]["mean_tddi"], abs=5e-4)
        assert float(row[3]) == pytest.approx(d["after"][s]["mean_tddi"], abs=5e-4)
        assert row[4].strip() == f"{100 * d['gain'][s]['mean_tddi']:.0f} %"
        inb = rows[(label, "Drel in 0.53-1.8")].strip("|").split("|")
        assert inb[2].strip() == f"{d['before'][s]['n_drel_in_band']}/" \
                                 f"{d['before'][s]['n_channels']}"
