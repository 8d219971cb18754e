"""Driver: speed step and lateral offset tracking with bounded overshoot, activity, config."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coach_rig_ros.config import ConfigError
from coach_rig_ros.vehicle import driver

MASS = 14500.0
R_WHEEL = 0.51
G = 9.81


def _resistance(v: float) -> float:
    return 0.006 * MASS * G + 0.5 * 1.2 * 3.0 * v * abs(v)


def test_config_block_loads() -> None:
    p = driver.load_driver()
    assert p.steering.preview == pytest.approx(25.0)
    assert p.speed.kp > 0
    with pytest.raises(ConfigError, match=r"driver\.steering\.previw"):
        driver.DriverParams.from_dict({"steering": {"previw": 3.0}}, "tracks.yaml")
    with pytest.raises(ConfigError, match="setpoint_weight"):
        driver.DriverParams.from_dict({"speed": {"setpoint_weight": 2.0}}, "tracks.yaml")


def test_speed_step_tracked_with_bounded_overshoot() -> None:
    d = driver.Driver(driver.load_driver())
    dt = 0.01
    v = 30.0 / 3.6
    v_ref = v
    vs = []
    torques = []
    for i in range(int(40.0 / dt)):
        if i * dt >= 2.0:
            v_ref = 40.0 / 3.6
        cmd = d.step(v, v_ref, 0.0, 0.0, dt)
        v += dt * (cmd.torque / R_WHEEL - _resistance(v)) / MASS
        vs.append(v)
        torques.append(cmd.torque)
    vs_a = np.array(vs)
    step = (40.0 - 30.0) / 3.6
    overshoot = (vs_a.max() - 40.0 / 3.6) / step
    assert overshoot < 0.15
    assert abs(vs_a[-1] - 40.0 / 3.6) < 0.02 * step  # settled
    t90 = np.argmax(vs_a > 30.0 / 3.6 + 0.9 * step) * dt - 2.0
    assert 1.0 < t90 < 15.0
    # bumpless start: no braking kick at t = 0
    assert abs(torques[0]) < 1.0
    assert max(torques) <= d.params.speed.torque_drive_max


def test_torque_saturation_and_anti_windup() -> None:
    d = driver.Driver(driver.DriverParams(speed=driver.SpeedGains(torque_drive_max=3000.0)))
    dt = 0.01
    v = 5.0
    for _ in range(int(60.0 / dt)):
        cmd = d.step(v, 15.0, 0.0, 0.0, dt)
        assert cmd.torque <= 3000.0 + 1e-9
        v += dt * (cmd.torque / R_WHEEL - _resistance(v)) / MASS
    # saturated for a long time; once there, no large windup overshoot
    peak = v
    for _ in range(int(60.0 / dt)):
        cmd = d.step(v, 15.0, 0.0, 0.0, dt)
        v += dt * (cmd.torque / R_WHEEL - _resistance(v)) / MASS
        peak = max(peak, v)
    assert peak < 15.0 + 0.3


def _single_track(offset0: float, speed: float, t_end: float, dt: float = 0.005,
                  params: driver.DriverParams | None = None
                  ) -> tuple[np.ndarray, driver.Driver]:
    """Linear single-track coach (front 5.6 t, rear 8.9 t, L = 6.1 m) with the driver."""
    m, L = MASS, 6.1
    a = L * 8.9 / 14.5  # CoG behind the front axle
    b = L - a
    iz = m * 3.3**2
    cf, cr = 3.9e5, 6.7e5  # N/rad per axle (tyre.yaml values at the static loads)
    d = driver.Driver(params or driver.load_driver())
    vy = r = psi = 0.0
    e = offset0  # lateral offset of the front axle centre, rightwards +
    hist = []
    for _ in range(int(t_end / dt)):
        cmd = d.step(speed, speed, e, psi, dt)
        delta = cmd.steer
        # ISO-like: lateral velocity leftwards +, yaw left +
        alpha_f = delta - (vy + a * r) / speed
        alpha_r = -(vy - b * r) / speed
        fyf, fyr = cf * alpha_f, cr * alpha_r
        vy += dt * ((fyf + fyr) / m - speed * r)
        r += dt * (a * fyf - b * fyr) / iz
        psi += dt * r
        e += dt * (-(speed * math.sin(psi) + (vy + a * r) * math.cos(psi)))
        hist.append((e, delta))
    return np.array(hist), d


def test_lateral_offset_tracked_with_bounded_overshoot() -> None:
    speed = 40.0 / 3.6
    hist, d = _single_track(0.5, speed, 40.0)
    e = hist[:, 0]
    assert abs(e[-1]) < 0.02
    assert -e.min() < 0.15 * 0.5  # overshoot below 15 %
    act = d.activity()
    assert act.steps == hist.shape[0]
    assert act.max_steer < 0.05
    assert act.max_steer_rate <= d.params.steering.steer_rate_max + 1e-9
    assert act.rms_steer == pytest.approx(np.sqrt(np.mean(hist[:, 1] ** 2)))
    assert act.max_lateral_offset == pytest.approx(0.5)
    # the correction is smooth: not a steering-rate limited bang-bang
    assert act.rms_steer_rate < 0.05


def test_steering_signs_and_limits() -> None:
    d = driver.Driver()
    # right of the path -> steer left (positive)
    assert d.step(10.0, 10.0, 0.3, 0.0, 0.01).steer > 0
    d.reset()
    # on the path but heading left -> previewed offset is left -> steer right
    assert d.step(10.0, 10.0, 0.0, 0.05, 0.01).steer < 0
    d.reset()
    # rate limit: one step of dt cannot move the angle more than steer_rate_max dt
    cmd = d.step(10.0, 10.0, 50.0, 0.0, 0.01)
    assert cmd.steer == pytest.approx(d.params.steering.steer_rate_max * 0.01)
    for _ in range(500):
        cmd = d.step(10.0, 10.0, 50.0, 0.0, 0.01)
    assert cmd.steer == pytest.approx(d.params.steering.steer_max)
    # curvature feed-forward: a left curve asks for L * kappa
    d.reset()
    assert d.step(10.0, 10.0, 0.0, 0.0, 1.0, curvature=0.01).steer == pytest.approx(0.061)
    with pytest.raises(driver.DriverError, match="e_y"):
        d.step(10.0, 10.0, float("nan"), 0.0, 0.01)
    with pytest.raises(driver.DriverError, match="dt"):
        d.step(10.0, 10.0, 0.0, 0.0, 0.0)
