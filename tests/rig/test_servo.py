from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.rig.servo import ServoBank, ServoConfig, ServoError

FS = 512.0


def _bank() -> ServoBank:
    cfgs = [ServoConfig(60.0, 0.7, 2), ServoConfig(60.0, 0.7, 2), ServoConfig(30.0, 0.5, 3),
            ServoConfig(80.0, 1.0, 1)]
    return ServoBank(cfgs, FS)


def test_block_size_invariance() -> None:
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.standard_normal((3000, 4)), axis=0) * 1e-4
    whole = _bank().process(x)
    for sizes in ([100] * 30, [1, 7, 64, 128, 1000, 1800], [3000]):
        bank = _bank()
        parts, start = [], 0
        for n in sizes:
            parts.append(bank.process(x[start:start + n]))
            start += n
        np.testing.assert_array_equal(np.vstack(parts), whole)


def test_zoh_is_exact_step_response_and_unit_dc_gain() -> None:
    cfg = ServoConfig(10.0, 0.3, 2)
    bank = ServoBank([cfg], FS)
    step = bank.process(np.ones((2000, 1)))[:, 0]
    wn, z = 2 * np.pi * 10.0, 0.3
    wd = wn * np.sqrt(1 - z * z)
    t = np.arange(2000) / FS  # y[k] = y(k dt): the response to the samples held before k
    exact = 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / np.sqrt(1 - z * z) * np.sin(wd * t))
    np.testing.assert_allclose(step, exact, atol=1e-12)
    assert step[-1] == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("method", ["zoh", "bilinear"])
def test_bandwidth(method: str) -> None:
    bank = ServoBank([ServoConfig(40.0, 1 / np.sqrt(2), 2)], FS, method=method)  # type: ignore[arg-type]
    h = np.abs(bank.frequency_response(np.array([0.0, 40.0]))[:, 0])
    assert h[0] == pytest.approx(1.0)
    tol = 1e-9 if method == "bilinear" else 0.05  # bilinear is pre-warped at the bandwidth
    assert h[1] == pytest.approx(1 / np.sqrt(2), abs=tol)


def test_reset_to_position_and_state_roundtrip() -> None:
    bank = _bank()
    bank.reset(np.array([0.01, -0.02, 0.03, 0.0]))
    out = bank.process(np.tile([0.01, -0.02, 0.03, 0.0], (50, 1)))
    np.testing.assert_allclose(out, np.tile([0.01, -0.02, 0.03, 0.0], (50, 1)), atol=1e-15)
    rng = np.random.default_rng(1)
    x = rng.standard_normal((200, 4))
    bank.process(x[:50])
    st = bank.get_state()
    ref = bank.process(x[50:])
    bank.set_state(st)
    np.testing.assert_array_equal(bank.process(x[50:]), ref)


def test_errors() -> None:
    with pytest.raises(ServoError, match="order"):
        ServoConfig(order=9)
    with pytest.raises(ServoError, match="samples x 4"):
        _bank().process(np.zeros((10, 3)))
    with pytest.raises(ServoError, match="Nyquist"):
        ServoBank([ServoConfig(300.0)], FS, method="bilinear")
