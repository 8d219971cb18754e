"""The open-world hidden-effect cases and their scoring (shared by ``test_open_world.py`` and
``benchmarks/open_world.py``).

Every case is measured in the realistic world (``config/synth.yaml`` ``world:``: manufacturing
scatter, a finer truth body, another road realisation with moved obstacles and another speed,
sensor installation, DAQ skew and anti-alias filter), each with its own world seed, and
diagnosed as the CLI does (bundled config: plausible families, the model-form budget, the
verdict) with the truth file deleted. Scoring reads the truth file's copy kept aside:

* in-family: the right family (and region or triad) -- as the ``cause``, or among the names of
  an ``ambiguous`` answer;
* no effect: ``none``;
* out of family: ``unexplained``, or ``ambiguous``, or an instrument fault found by the data
  quality screening (a clipped channel is not the coach's fault, and naming it is more than
  ``unexplained`` says); never a confident single in-family cause with a gain above 30 %;
* intervals: a fitted parameter's 95 % interval (value +- 1.96 std) covers the truth (for a
  rotated sensor: the hidden rotation plus that triad's drawn installation rotation).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any, NamedTuple

DURATION_S = 8.0
ELEMENT_LENGTH = 1.0
CB_MODES = 60


class Case(NamedTuple):
    id: str
    effect: str | None          # hidden effect(s), ';'-separated
    kind: str                   # in | none | out
    cause: str                  # the right hypothesis (in-family), else ''
    truth: dict[str, float]     # hidden parameter values of the right hypothesis
    seed: int


IN_FAMILY = (
    Case("damping-2.5pc", "damping:r1=0.025,r2=0.025,r3=0.025,r4=0.025,above=0.1", "in",
         "damping", {"scale": 2.5}, 201),
    Case("damping-6pc", "damping:r1=0.06,r2=0.06,r3=0.06,r4=0.06,above=0.1", "in",
         "damping", {"scale": 6.0}, 202),
    # the realistic truth body already keeps 1.5 x the model's modes on a finer mesh
    # (config/synth.yaml world.body: 90 for the model's 60), so a truth "keeping 100 modes"
    # differs from no effect by ten modes above the 90th: no case of the family. The two
    # magnitudes are therefore 130 and 170 kept modes, both above the world's 90 and inside
    # the extension's prior range (60 to 3 x 60, families/modes.py).
    Case("modes-130", "modes:n_modes=130", "in", "modes", {"n_modes": 130.0}, 203),
    Case("modes-170", "modes:n_modes=170", "in", "modes", {"n_modes": 170.0}, 204),
    Case("mounts-soft", "mounts:scale=0.5", "in", "mounts", {"scale": 0.5}, 205),
    Case("mounts-stiff", "mounts:scale=2.0", "in", "mounts", {"scale": 2.0}, 206),
    Case("joint-rear-overhang", "joint:region=rear_overhang,scale=0.4", "in",
         "joint:rear_overhang", {"scale": 0.4}, 207),
    Case("joint-door-portals", "joint:region=right_door_portals,scale=0.25", "in",
         "joint:right_door_portals", {"scale": 0.25}, 208),
    Case("damper-worn", "damper:rebound=0.5,compression=0.7", "in", "damper",
         {"rebound": 0.5, "compression": 0.7}, 209),
    Case("damper-hard", "damper:rebound=1.6,compression=1.3", "in", "damper",
         {"rebound": 1.6, "compression": 1.3}, 210),
    Case("payload-2000", "payload:mass_kg=2000", "in", "payload", {"mass_kg": 2000.0}, 211),
    Case("payload-800", "payload:mass_kg=800", "in", "payload", {"mass_kg": 800.0}, 212),
    Case("tyre-long-soft", "tyre_long:stiffness_scale=0.4,relaxation_scale=1.0", "in",
         "tyre_long", {"stiffness_scale": 0.4}, 213),
    Case("tyre-long-stiff", "tyre_long:stiffness_scale=2.5,relaxation_scale=1.0", "in",
         "tyre_long", {"stiffness_scale": 2.5}, 214),
    Case("sensor-acdov-rx15", "sensor:location=ACDOV,rx=15", "in", "sensor:ACDOV",
         {"rx": 15.0, "ry": 0.0, "rz": 0.0}, 215),
    Case("sensor-acfnh", "sensor:location=ACFNH,rx=0,ry=-10,rz=6", "in", "sensor:ACFNH",
         {"rx": 0.0, "ry": -10.0, "rz": 6.0}, 216),
)
NO_EFFECT = tuple(Case(f"no-effect-{k}", None, "none", "", {}, 300 + k) for k in range(8))
OUT_OF_FAMILY = (
    Case("airspring-0.5", "airspring:volume_scale=0.5", "out", "", {}, 401),
    Case("bushing-rear-0.3", "bushing:scale=0.3,axle=rear", "out", "", {}, 402),
    Case("tyre-radial-1.3", "tyre_radial:scale=1.3", "out", "", {}, 403),
    Case("clipped-ACFNHZ", "clipping:channel=ACFNHZ,level=1.5", "out", "", {}, 404),
)
CASES = (*IN_FAMILY, *NO_EFFECT, *OUT_OF_FAMILY)


def run_case(case: Case, root: str, duration_s: float = DURATION_S) -> dict[str, Any]:
    """Synthesize the case's bag in the realistic world and diagnose it with the truth file
    moved aside (returned with the diagnosis as ``"truth"`` for scoring). The diagnosis is also
    written to ``<root>/<id>.diagnosis.json``; a case whose file is already there is read back
    instead (a benchmark run that was stopped resumes where it was)."""
    from coach_rig_ros.diagnosis.pipeline import diagnose
    from coach_rig_ros.simulation import ModelSpec
    from coach_rig_ros.synth.synthesize import synthesize, truth_path

    done = Path(root) / f"{case.id}.diagnosis.json"
    if done.exists():
        return dict(json.loads(done.read_text()))
    spec = ModelSpec(element_length=ELEMENT_LENGTH, cb_modes=CB_MODES,
                     cache_dir=str(Path(root) / "cb"))
    bag = synthesize(Path(root) / case.id, duration_s=duration_s, seed=case.seed,
                     model_spec=spec, effects=case.effect.split(";") if case.effect else [],
                     fidelity="realistic", overwrite=True)
    kept = Path(root) / f"{case.id}.answer.json"
    shutil.move(str(truth_path(bag)), kept)
    d = diagnose(bag, spec).to_dict()
    d["truth"] = json.loads(kept.read_text())
    done.write_text(json.dumps(d, indent=1))
    return d


def _named(d: dict[str, Any]) -> list[str]:
    o = d["outcome"]
    return [c["name"] for c in o["candidates"]] if o["kind"] in ("cause", "ambiguous") else []


def right_cause(case: Case, d: dict[str, Any]) -> bool:
    """In-family: the right hypothesis is the cause or among the ambiguous names."""
    return case.cause in _named(d)


def false_cause(d: dict[str, Any]) -> bool:
    """A no-effect bag named a cause (``none`` and ``unexplained`` are not causes)."""
    return d["outcome"]["kind"] in ("cause", "ambiguous")


def confident_wrong(d: dict[str, Any]) -> bool:
    """Out of family: a single in-family cause with a target gain above 30 %."""
    g = d["gain"]["targets"]["mean_tddi"]
    return d["outcome"]["kind"] == "cause" and g is not None and g > 0.30


def data_faults(d: dict[str, Any]) -> list[str]:
    """The channels the data-quality screening found faulty (``channel kind``)."""
    return [f"{f['channel']} {f['kind']}" for f in d["data_quality"]["faults"]]


def honest_out(d: dict[str, Any]) -> bool:
    """Out of family: ``unexplained`` / ``ambiguous`` or an instrument fault found, and no
    confident wrong cause."""
    found = d["outcome"]["kind"] in ("unexplained", "ambiguous") or bool(data_faults(d))
    return found and not confident_wrong(d)


def truth_values(case: Case, d: dict[str, Any]) -> dict[str, float]:
    """The truth of the right hypothesis's parameters; a rotated sensor's angles include the
    triad's drawn installation rotation (small angles add)."""
    out = dict(case.truth)
    if case.cause.startswith("sensor:"):
        loc = case.cause.split(":")[1]
        for e in d["truth"]["world"]["effects"]:
            if e["family"] == "sensor" and e["params"]["location"] == loc:
                for ax in ("rx", "ry", "rz"):
                    out[ax] += float(e["params"][ax])
    return out


def coverage(case: Case, d: dict[str, Any]) -> list[tuple[str, bool, float]]:
    """Per fitted parameter of a right single cause: (name, 95 % interval covers the truth,
    relative width 2 x 1.96 std / |truth| -- absolute width in deg for sensor angles)."""
    if d["outcome"]["kind"] != "cause" or d["cause"] != case.cause:
        return []
    truth = truth_values(case, d)
    out = []
    for name, p in d["parameters"].items():
        std = p["std"] if p["std"] is not None else float("inf")
        t = truth[name]
        covers = abs(p["value"] - t) <= 1.96 * std
        width = 2 * 1.96 * std
        out.append((name, covers, width if name in ("rx", "ry", "rz") else width / abs(t)))
    return out


__all__ = ["CASES", "IN_FAMILY", "NO_EFFECT", "OUT_OF_FAMILY", "Case", "confident_wrong",
           "coverage", "data_faults", "false_cause", "honest_out", "right_cause", "run_case",
           "truth_values"]
