"""``coach-rig bag noise``: seeded test inputs -- sensor bags and rig drives."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coach_rig_ros.cli import main


def test_bag_noise_writes_a_rig_drive(tmp_path: Path) -> None:
    """``coach-rig bag noise --rig 10ch`` writes a drive for the rig: its actuator channels in
    their drive units on /rig/drive (pairwise: the force actuators in N), which the rig
    node's replay input accepts."""
    from coach_rig_ros.bags import read_bag
    from coach_rig_ros.rig.layout import load_layout

    layout = load_layout("10ch")
    assert main(["bag", "noise", "--rig", "10ch", "--duration", "20", "--out",
                 str(tmp_path / "d")]) == 0
    drive = read_bag(tmp_path / "d", topic="/rig/drive")
    assert drive.names == layout.names and set(drive.units) == {"m"}
    middle = drive.data[512:-512]   # inside the 1 s fades
    assert np.allclose(middle.std(axis=0), 0.002, rtol=0.1), middle.std(axis=0)
    assert main(["bag", "noise", "--rig", "10ch", "--control", "pairwise", "--duration", "4",
                 "--out", str(tmp_path / "p")]) == 0
    pairwise = read_bag(tmp_path / "p", topic="/rig/drive")
    assert pairwise.units == tuple(layout.drive_units("pairwise")) and "N" in pairwise.units
    assert main(["bag", "noise", "--rig", "10ch", "--channels", "accelerations",
                 "--out", str(tmp_path / "x")]) == 2
