"""Benchmark: the modal signature of every effect family on the linearised coach.

For the nominal default coach on its tyres at 40 km/h (:mod:`coach_rig_ros.vehicle.
linearised`) and for the model with one effect at the open-world suite's magnitudes, the
complex modes at the accelerometers (:mod:`coach_rig_ros.modal.model`). Printed per effect:
the relative frequency and damping change of each nominal mode that carries at least
``--share`` (1.5 %) of the response under white wheel-centre forces, followed to the
effect's model by MAC (with a penalty on the frequency change). This is what modal evidence
can tell apart, against what the OMA resolves (frequency std ~0.4 %, damping std ~25 % on
60 s of proving ground).

Run: ``python benchmarks/modal_signatures.py [--effects FAMILY:P=V,...;...] [--share 0.015]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from coach_rig_ros.modal.model import ModelModes, model_modes
from coach_rig_ros.modal.pairing import follow_modes
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.synth.truth import apply_effects, as_effect, truth_tyres
from coach_rig_ros.vehicle.linearised import proving_ground_state_space
from coach_rig_ros.vehicle.tyre import load_tyres

EFFECTS = ("mounts:scale=0.5", "mounts:scale=2.0", "joint:region=rear_overhang,scale=0.4",
           "joint:region=right_door_portals,scale=0.25", "damper:rebound=0.5,compression=0.7",
           "damping:r1=0.025,r2=0.025,r3=0.025,r4=0.025,above=0.1", "payload:mass_kg=2000",
           "tyre_long:stiffness_scale=0.4,relaxation_scale=1.0", "airspring:volume_scale=0.5",
           "bushing:scale=0.3,axle=rear", "tyre_radial:scale=1.3")


def coach_modes(spec: ModelSpec, effects: Sequence[str], speed_kmh: float = 40.0) -> ModelModes:
    """The linearised coach with ``effects`` (tyre effects included) at its accelerometers."""
    effs = [as_effect(e) for e in effects]
    sim = apply_effects(spec, effs, mode="road")
    model = proving_ground_state_space(sim, speed_kmh, truth_tyres(effs, load_tyres()))
    acc = [i for i, sp in enumerate(sim.sensors.specs) if sp.quantity == "acceleration"]
    return model_modes(model, sim.assembly, sim.sensors.Ca[acc],
                       [sim.sensors.specs[i].name for i in acc], 1.0, 45.0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--effects", default=";".join(EFFECTS), help="';'-separated effects")
    ap.add_argument("--share", type=float, default=0.015, help="modes carrying at least this "
                    "share of the response")
    a = ap.parse_args()
    spec = ModelSpec()
    nominal = coach_modes(spec, [])
    keys = [k for k in range(len(nominal.frequency_hz)) if nominal.observed[k] >= a.share]
    print("nominal modes [Hz] (damping %): " + ", ".join(
        f"{nominal.frequency_hz[k]:.2f} ({100 * nominal.damping[k]:.1f})" for k in keys))
    print("per effect: frequency change % / damping change % of each of those modes")
    for text in [e for e in a.effects.split(";") if e]:
        t0 = time.perf_counter()
        m = coach_modes(spec, [text])
        cells = []
        for k, j in zip(keys, follow_modes(nominal, keys, m), strict=True):
            cells.append(f"{100 * (m.frequency_hz[j] / nominal.frequency_hz[k] - 1):+5.1f}/"
                         f"{100 * (m.damping[j] / nominal.damping[k] - 1):+4.0f}")
        print(f"{text[:44]:44s} " + " ".join(cells) + f"  ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
