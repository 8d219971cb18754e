"""Benchmark: OMA on the linearised coach, a model whose modes are known exactly.

The default coach on its tyres at 40 km/h is linearised (:mod:`coach_rig_ros.vehicle.
linearised`), driven by independent white forces at the 12 wheel-centre directions and
simulated exactly, mode by mode (:func:`coach_rig_ros.modal.model.simulate_modal`, modes up
to 80 Hz); its accelerations at the catalog's accelerometers get 2 % sensor noise and go
through :func:`coach_rig_ros.modal.oma.identify` with the bundled settings. Printed per model
mode that is body-dominated (>= 50 % of its kinetic energy in the body) and carries at least
``--observed`` of the band's response: the model's frequency and damping, the identified
mode paired with it (smallest |df|/f + 1 - MAC), the errors and the MAC; the issue's targets
are 1 %, 20 % and 0.9. With PyOMA (``pip install --no-deps Py_OMA==1.5`` plus pandas,
seaborn, mplcursors) importable, its SSI-cov is run on the same data at the model's
frequencies as a reference.

Run: ``python benchmarks/oma_linear_coach.py [--seconds 120] [--observed 0.02]
[--max-order 80]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from coach_rig_ros.modal.measured import load_modal_config
from coach_rig_ros.modal.model import model_modes, simulate_modal
from coach_rig_ros.modal.oma import identify
from coach_rig_ros.modal.shapes import mac_matrix
from coach_rig_ros.simulation import ModelSpec, build_simulator
from coach_rig_ros.vehicle.linearised import proving_ground_state_space

RATE = 256.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=120.0)
    ap.add_argument("--observed", type=float, default=0.02)
    ap.add_argument("--max-order", type=int, default=None)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    sim = build_simulator(ModelSpec(), mode="road")
    model = proving_ground_state_space(sim, 40.0)
    acc = [i for i, sp in enumerate(sim.sensors.specs) if sp.quantity == "acceleration"]
    names = [sim.sensors.specs[i].name for i in acc]
    ca = sim.sensors.Ca[acc]
    config = load_modal_config()
    if a.max_order:
        config = dataclasses.replace(config, max_order=a.max_order)
    mm = model_modes(model, sim.assembly, ca, names, config.fmin_hz, config.fmax_hz)
    rng = np.random.default_rng(a.seed)
    t0 = time.perf_counter()
    u = 2000.0 * rng.standard_normal((round(a.seconds * RATE), len(model.input_names)))
    y = simulate_modal(model, ca, u, RATE, 80.0)
    y += 0.02 * y.std(axis=0) * rng.standard_normal(y.shape)
    t1 = time.perf_counter()
    res = identify(y, RATE, names, config)
    t2 = time.perf_counter()
    print(f"linearised coach: {len(mm.frequency_hz)} modes in {config.fmin_hz:g}-"
          f"{config.fmax_hz:g} Hz, {len(names)} accelerometers, {a.seconds:g} s "
          f"(simulated in {t1 - t0:.1f} s); OMA {t2 - t1:.1f} s: {len(res.modes)} modes")
    print("  model f [Hz] zeta[%] share | OMA f [Hz] zeta[%]  df [%] dzeta [%]   MAC  ok")
    targets = np.nonzero((mm.observed >= a.observed) & (mm.body_share() >= 0.5))[0]
    ok = 0
    for k in targets:
        cost = [abs(m.frequency_hz - mm.frequency_hz[k]) / mm.frequency_hz[k]
                + 1 - mac_matrix(mm.shapes[:, k], m.shape)[0, 0] for m in res.modes]
        m = res.modes[int(np.argmin(cost))]
        df = m.frequency_hz / mm.frequency_hz[k] - 1
        dz = m.damping / mm.damping[k] - 1
        mac = mac_matrix(mm.shapes[:, k], m.shape)[0, 0]
        good = abs(df) <= 0.01 and abs(dz) <= 0.2 and mac >= 0.9
        ok += good
        print(f"  {mm.frequency_hz[k]:11.3f} {100 * mm.damping[k]:6.2f} {100 * mm.observed[k]:5.1f}"
              f" | {m.frequency_hz:9.3f} {100 * m.damping:7.2f} {100 * df:+7.2f} {100 * dz:+8.1f}"
              f" {mac:6.3f}  {'yes' if good else 'no'}")
    print(f"recovered within 1 % / 20 % / MAC 0.9: {ok} of {len(targets)}")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import PyOMA  # type: ignore[import-not-found]
    except ImportError:
        print("PyOMA not importable: no reference run")
        return 0
    from coach_rig_ros.modal.oma import condition

    yd, rate = condition(y, RATE, config)
    _, raw = PyOMA.SSIcovStaDiag(yd, rate, res.block_rows, ordmax=config.max_order)
    print("PyOMA 1.5 SSI-cov (its stable poles within 0.05 Hz of the model's frequency):")
    for k in targets:
        try:
            ref = PyOMA.SSIModEX([float(mm.frequency_hz[k])], raw)
        except ValueError:
            print(f"  {mm.frequency_hz[k]:9.3f} -> no stable pole")
            continue
        f, z = float(ref["Frequencies"][0]), float(ref["Damping"][0])
        mac = mac_matrix(mm.shapes[:, k], np.asarray(ref["Mode Shapes"])[:, 0])[0, 0]
        print(f"  {mm.frequency_hz[k]:9.3f} -> {f:9.3f} Hz  zeta {100 * z:5.2f} % (model "
              f"{100 * mm.damping[k]:.2f})  MAC {mac:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
