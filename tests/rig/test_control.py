from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.rig.control import (
    ControlError,
    ForcePairConfig,
    PairForceController,
    servo_delay,
)
from coach_rig_ros.rig.servo import ServoBank, ServoConfig

FS = 512.0
K_ROD = 5e7


def _closed_loop(delays: list[float] | None) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Servo-lagged force actuator pushing through rod + compliant specimen on a moving spindle.

    Force of the actuator on the specimen: ``F = k_true (x_act - x_motion)`` with ``k_true``
    the series stiffness of rod and specimen; the controller only knows it to 50 %.
    """
    n = 4096
    t = np.arange(n) / FS
    x_motion = 0.01 * np.sin(2 * np.pi * 1.5 * t)
    f_cmd = 2000.0 * np.sin(2 * np.pi * 0.7 * t) + 500.0
    k_true = 1 / (1 / K_ROD + 1 / 2e6)
    k_guess = 1.5 * k_true
    ctrl = PairForceController([ForcePairConfig("FL_X", "RL_X", kp=0.5, ki=100.0,
                                                loop_stiffness=k_guess)], [K_ROD], FS,
                               servo_delays=delays)
    servo = ServoBank([ServoConfig(50.0, 0.7, 2)], FS)
    force = 0.0
    f_hist = np.empty(n)
    for k in range(n):
        # reference: the partner's motion (the spindle displacement itself is not measured)
        x_cmd = ctrl.step(np.array([f_cmd[k]]), np.array([force]), np.array([x_motion[k]]))
        force = (servo.process(x_cmd[None, :])[0, 0] - x_motion[k]) * k_true
        f_hist[k] = force
    return f_cmd, f_hist, k_true, k_guess


def _rel_error(f_cmd: np.ndarray, f: np.ndarray) -> float:
    settled = slice(1024, None)
    return float(np.sqrt(np.mean((f[settled] - f_cmd[settled]) ** 2)) / np.std(f_cmd))


def test_pi_pair_tracks_force_on_moving_compliant_specimen() -> None:
    f_cmd, f_lead, k_true, k_guess = _closed_loop([servo_delay(50.0, 0.7, 2)])
    _, f_nolead, _, _ = _closed_loop(None)
    err_lead, err_nolead = _rel_error(f_cmd, f_lead), _rel_error(f_cmd, f_nolead)
    assert err_lead < 0.03
    assert err_nolead > 2 * err_lead  # the servo-delay lead matters on a moving specimen
    # feed-forward alone (no PI) with the rough stiffness misses by a third
    assert _rel_error(f_cmd, f_cmd / k_guess * k_true) > 0.3


def test_integrator_anti_windup_and_state() -> None:
    ctrl = PairForceController([ForcePairConfig("FR_Y", "RR_Y", kp=0.0, ki=10.0,
                                                integrator_limit=0.01)], [K_ROD], FS)
    for _ in range(10000):  # a force that can never be reached
        x = ctrl.step(np.array([1e5]), np.array([0.0]), np.array([0.0]))
    assert x[0] == pytest.approx(1e5 / K_ROD + 0.01)  # feed-forward + clamped integral
    st = ctrl.get_state()
    ctrl.reset()
    assert ctrl.get_state()[0] == 0
    ctrl.set_state(st)
    assert ctrl.step(np.array([1e5]), np.array([0.0]), np.array([0.0]))[0] == pytest.approx(x[0])


def test_bad_config() -> None:
    with pytest.raises(ControlError, match="must differ"):
        ForcePairConfig("FL_X", "FL_X")
    with pytest.raises(ControlError, match="loop stiffness"):
        PairForceController([ForcePairConfig("FL_X", "RL_X")], [0.0], FS)
    with pytest.raises(ControlError, match=r"\(1,\) arrays"):
        PairForceController([ForcePairConfig("FL_X", "RL_X")], [K_ROD], FS).step(
            np.zeros(2), np.zeros(2), np.zeros(2))
