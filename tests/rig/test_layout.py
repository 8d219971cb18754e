from __future__ import annotations

from pathlib import Path

import pytest

from coach_rig_ros.config import ConfigError
from coach_rig_ros.rig.layout import LayoutError, load_layout

TEN = ("FL_Z", "FL_X", "FR_Z", "FR_X", "FR_Y", "RL_Z", "RL_X", "RR_Z", "RR_X", "RR_Y")


def test_bundled_layouts() -> None:
    ten = load_layout("10ch")
    assert ten.names == TEN
    assert {a.axis for a in ten.actuators if a.spindle in ("FL", "RL")} == {"X", "Z"}
    eleven = load_layout("11ch")
    assert set(eleven.names) == {*TEN, "FL_Y"}
    assert ten.drive_units("displacement") == ("m",) * 10
    units = dict(zip(ten.names, ten.drive_units("pairwise"), strict=True))
    assert [n for n, u in units.items() if u == "N"] == ["RL_X", "RR_X"]  # no lateral pair
    pairs = eleven.force_pairs("pairwise")
    assert ("FR_Y", "FL_Y") in [(p.motion, p.force) for p in pairs]
    z = ten.actuators[ten.index("FL_Z")]
    assert z.limits.stroke == (-0.125, 0.125)
    assert z.servo.bandwidth_hz == 60.0
    assert z.rod_stiffness == 5e7
    assert ten.servo_bank(512.0).n_actuators == 10
    assert ten.force_controller("pairwise", 512.0).n_pairs == 2


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "rig.yaml"
    p.write_text(text)
    return p


BASE = """
axis_defaults:
  Z: {limits: {stroke: [-0.1, 0.1], max_velocity: 1.0, max_acceleration: 100.0},
      servo: {bandwidth_hz: 40.0}, rod_stiffness: 1.0e+7}
  X: {limits: {stroke: [-0.1, 0.1], max_velocity: 1.0, max_acceleration: 100.0},
      servo: {bandwidth_hz: 40.0}, rod_stiffness: 1.0e+7}
layouts:
  t:
    actuators: [FL_Z, FL_X, RL_X]
    overrides: {FL_Z: {rod_stiffness: 2.0e+7}}
    control_modes: {pairwise: [{motion: FL_X, force: RL_X}]}
"""


def test_overrides_and_errors(tmp_path: Path) -> None:
    lay = load_layout("t", _write(tmp_path, BASE))
    assert lay.actuators[0].rod_stiffness == 2e7
    assert lay.actuators[1].rod_stiffness == 1e7
    assert lay.force_pairs("displacement") == ()
    with pytest.raises(LayoutError, match="control mode 'force' not declared"):
        lay.force_pairs("force")
    with pytest.raises(ConfigError, match="unknown rig layout 'x'"):
        load_layout("x", _write(tmp_path, BASE))
    with pytest.raises(LayoutError, match="not <spindle>_<axis>"):
        load_layout("t", _write(tmp_path, BASE.replace("RL_X]", "RL_Q]")))
    with pytest.raises(LayoutError, match="acts along different axes"):
        load_layout("t", _write(tmp_path, BASE.replace("force: RL_X", "force: FL_Z")))
    with pytest.raises(LayoutError, match="'RR_X' is not in the layout"):
        load_layout("t", _write(tmp_path, BASE.replace("force: RL_X", "force: RR_X")))
    with pytest.raises(LayoutError, match="unknown control mode 'torque'"):
        load_layout("t", _write(tmp_path, BASE.replace("{pairwise:", "{torque:")))
    with pytest.raises(ConfigError, match=r"unknown key layouts\.t\.colour"):
        load_layout("t", _write(tmp_path, BASE + "    colour: red\n"))
    with pytest.raises(ConfigError, match=r"axis_defaults\.Z\.servo .*bandwidth_hz must be > 0"):
        load_layout("t", _write(tmp_path, BASE.replace("bandwidth_hz: 40.0}", "bandwidth_hz: -4.0}",
                                                        1)))
