"""Virtual proving ground: nominal coach on its tyres over the default loop with the driver.

Small mesh (1 m elements, 60 CB modes). One run of the synthesizer's default track, speed and
duration (``config/synth.yaml``: the 600 m loop at 40 km/h, 60 s), shared by the tests.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from coach_rig_ros.signals.bands import band_energies
from coach_rig_ros.signals.psd import PSDConfig, welch_psd
from coach_rig_ros.simulation import ModelSpec, build_simulator
from coach_rig_ros.vehicle.road import Section, TrackConfig, build_track
from coach_rig_ros.vehicle.vpg import (
    ProvingGround,
    VPGConfig,
    VPGError,
    VPGResult,
    load_default_track,
    load_vpg_config,
)

SPEC = ModelSpec(element_length=1.0, cb_modes=60)


@cache
def _nominal() -> VPGResult:
    from coach_rig_ros.synth.synthesize import load_synth_config

    d = load_synth_config().defaults
    sim = build_simulator(SPEC, mode="road")
    return ProvingGround(sim, load_default_track(d.track), speed_kmh=d.speed_kmh).run(
        d.duration_s)


def test_run_is_stable_and_on_track() -> None:
    res = _nominal()
    print(res.summary())
    assert np.all(np.isfinite(res.history.data))
    assert res.newton_failures == 0
    a = res.activity
    # lateral offset bounded and reported; smooth driver (thesis 3.5.1)
    assert a.max_lateral_offset < 0.10
    assert a.rms_lateral_offset < 0.03
    assert a.rms_steer < np.radians(0.5)
    assert a.steps == res.history.n_samples
    # speed held, distance travelled, tyres mostly on the ground
    assert abs(np.mean(res.speed) * 3.6 - 40.0) < 0.5
    assert abs(res.distance[-1] - res.distance[0] - 40.0 / 3.6 * res.time[-1]) < 2.0
    assert np.max(res.lift_off_fraction) < 0.02
    assert res.history.names[:1] == ("ACFNHX",) and len(res.history.names) == 58


def test_static_loads_carried_and_spindle_forces_wheel_fixed() -> None:
    res = _nominal()
    h = res.history
    fz = {w: np.mean(h.channel(f"F{w}Z")) for w in ("FAV", "FAH", "DAV", "DAH")}
    # mean vertical spindle force = static wheel load (front ~27.5 kN, rear ~44 kN)
    assert 25e3 < fz["FAV"] < 30e3 and 25e3 < fz["FAH"] < 30e3
    assert 40e3 < fz["DAV"] < 48e3 and 40e3 < fz["DAH"] < 48e3
    # rolling: driven rear wheels push forwards (x rearwards: negative), front ones drag
    assert np.mean(h.channel("FDAVX")) < 0 < np.mean(h.channel("FFAVX"))


def test_vertical_body_accelerations_show_the_thesis_bands() -> None:
    """Energy concentrated in 1-2 Hz (sprung-mass bounce/pitch) and 8-12 Hz (powertrain,
    body bending, axle hop): both are local maxima of the band energy density, and 8-12 Hz
    holds a large share (the rear section B also carries 12-20 Hz, so the upper side of the
    8-12 Hz peak is asserted on the median over the accelerometers); the spindle-force PSDs
    extend to ~25 Hz and fall off beyond."""
    res = _nominal()
    h = res.history
    p = welch_psd(h.data, h.sample_rate, PSDConfig(segment_s=4.0))
    bands = ((0.5, 1.0), (1.0, 2.0), (2.0, 4.0), (8.0, 12.0), (12.0, 20.0), (20.0, 45.0))
    width = np.array([b[1] - b[0] for b in bands])
    e = band_energies(p, bands)
    zs = [i for i, n in enumerate(h.names) if n.startswith("AC") and n.endswith("Z")]
    share = e[:, zs] / np.sum(band_energies(p, ((0.5, 45.0),))[:, zs], axis=0)
    dens = e[:, zs] / width[:, None]
    assert np.all(dens[1] > dens[0]) and np.all(dens[1] > dens[2])     # 1-2 Hz peak
    assert np.all(dens[3] > dens[2])                                   # 8-12 Hz peak
    assert np.median(dens[3]) > 2.0 * np.median(dens[4])
    assert np.median(share[3]) > 0.25
    assert np.median(share[1]) > 0.10
    assert np.median(share[1] + share[3]) > 0.45      # most energy in the two bands
    # spindle forces: content to ~25 Hz, then a much lower density (vertical 20x, the
    # longitudinal ones, with the fore-aft wheel modes and obstacle impacts, 5x)
    f = p.frequencies
    for n, drop in (("FFAVZ", 20), ("FFAHZ", 20), ("FDAVZ", 20), ("FDAHZ", 20), ("FFAVX", 5),
                    ("FDAVX", 5)):
        v = p.values[:, h.names.index(n)]
        assert np.mean(v[(f >= 25) & (f < 45)]) < np.mean(v[(f >= 10) & (f < 25)]) / drop, n


def test_flat_road_no_excitation_and_bad_setup() -> None:
    flat = build_track(TrackConfig(name="flat", sections=(Section(length=200.0),)))
    sim = build_simulator(SPEC, mode="road")
    res = ProvingGround(sim, flat, speed_kmh=30.0, config=VPGConfig(settle_s=0.5)).run(2.0)
    acc = [i for i, n in enumerate(res.history.names) if n.startswith("AC")]
    assert np.max(np.abs(res.history.data[:, acc])) < 0.01      # g: nothing but start-up
    assert res.activity.max_lateral_offset < 0.01
    with pytest.raises(VPGError, match="road-mode"):
        ProvingGround(build_simulator(SPEC, mode="rig"), flat)
    with pytest.raises(VPGError, match="duration_s"):
        ProvingGround(sim, flat).run(0.0)
    assert load_vpg_config().tyre_substeps >= 1


def test_the_compiled_sample_loop_equals_the_python_hook_path_bit_for_bit() -> None:
    """The proving ground advances each sample inside one compiled loop (wheel states, driver
    and tyres, integrator step). The same driver + tyre kernel called as a Python
    ``wheel_force_fn`` through ``Simulator.step_road`` -- the generic road-mode path, one
    Python call per sample -- gives the same states, wheel forces and driver record to the
    last bit, block after block."""
    from coach_rig_ros.vehicle.vpg import _hook_kernel

    track = load_default_track()
    compiled = ProvingGround(build_simulator(SPEC, mode="road"), track)
    hooked = ProvingGround(build_simulator(SPEC, mode="road"), track)
    cfg = hooked.config
    for _ in range(3):
        n = 64
        y_c, rec_c, load_c = compiled._block(n, None)
        recs: list[tuple[np.ndarray, ...]] = []

        def hook(t: float, ws: object, pg: ProvingGround = hooked,
                 recs: list[tuple[np.ndarray, ...]] = recs) -> np.ndarray:
            _hook_kernel(t, pg._h, pg._v0, cfg.start_s, ws.position, ws.velocity, ws.steer,
                         pg._steer0, pg._p0, pg._xdes, pg._ydes, pg._z0, pg._steered,
                         pg._driven, pg._brake_share, pg._inertia, pg._contacts, pg._gi,
                         pg._g0, pg._curv, pg._params, pg._omega, pg._slip, pg._dparams,
                         pg._dstate, cfg.tyre_substeps, float(cfg.compliance_steer), pg._rear,
                         pg._forces, pg._sforces, pg._load, pg._rec)
            recs.append((pg._rec.copy(), pg._load.copy(), pg._sforces.copy()))
            return pg._forces.copy()

        raw_h = hooked.sim.step_road(n, hook)
        np.testing.assert_array_equal(np.array([r[0] for r in recs]), rec_c)
        np.testing.assert_array_equal(np.array([r[1] for r in recs]), load_c)
        for a, b in ((compiled.sim._x, hooked.sim._x), (compiled.sim._v, hooked.sim._v),
                     (compiled.sim._F, hooked.sim._F), (compiled._omega, hooked._omega),
                     (compiled._dstate, hooked._dstate)):
            np.testing.assert_array_equal(a, b)
        y_h = hooked.sim.sensors.evaluate(raw_h, wheel_forces=np.array([r[2] for r in recs]))
        np.testing.assert_array_equal(y_c, y_h)
    assert compiled.sim.n_samples == hooked.sim.n_samples == 3 * 64
