"""synthesize: measured bag + sidecar, deterministic for a seed, effects not in the bag."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.bags import MEASURED_TOPIC, bag_info, read_bag
from coach_rig_ros.channels import load_catalog
from coach_rig_ros.families import make_effect
from coach_rig_ros.simulation import ModelSpec
from coach_rig_ros.synth.synthesize import (
    NoiseConfig,
    SynthError,
    read_truth,
    synthesize,
    truth_path,
)

SPEC = ModelSpec(element_length=1.0, cb_modes=60)
EFFECTS = ("mounts:scale=0.7", "sensor:location=ACFOH,rz=5")


def _files(bag: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(bag.iterdir())}


def test_bag_is_bit_identical_for_a_seed_and_differs_for_another(tmp_path: Path) -> None:
    bags = []
    for sub, seed in (("a", 7), ("b", 7), ("c", 8)):
        bags.append(synthesize(tmp_path / sub / "pg", duration_s=1.5, seed=seed,
                               effects=EFFECTS, model_spec=SPEC))
    fa, fb, fc = (_files(b) for b in bags)
    assert fa == fb
    assert fa["metadata.yaml"] != b"" and fa != fc
    assert truth_path(bags[0]).read_bytes() == truth_path(bags[1]).read_bytes()


def test_recorded_channels_truth_sidecar_and_clean_metadata(tmp_path: Path) -> None:
    out = synthesize(tmp_path / "pg", duration_s=1.5, seed=3, effects=EFFECTS,
                     model_spec=SPEC)
    th = read_bag(out, topic=MEASURED_TOPIC)
    cat = load_catalog()
    assert th.names == cat.recorded_names() and len(th.names) == 54
    assert not {"ACBNHZ", "ACBOHX", "ACBOHY", "ACBOHZ"} & set(th.names)
    assert th.sample_rate == 512.0 and th.n_samples == round(1.5 * 512)
    # the sidecar records the truth; nothing in the bag names the effects
    tp = truth_path(out)
    assert tp.parent == out.parent and not (out / tp.name).exists()
    truth = read_truth(out)
    assert [e.family for e in truth.effects] == ["mounts", "sensor"]
    assert truth.effects[0] == make_effect("mounts", scale=0.7)
    assert truth.seed == 3 and truth.track == "proving_ground" and truth.speed_kmh == 40.0
    assert json.loads(tp.read_text())["model"]["cb_modes"] == 60
    text = b"".join(p.read_bytes() for p in out.iterdir())
    for word in (b"mounts", b"sensor:", b"scale", b"truth", b"ACFOH,"):
        assert word not in text
    info = bag_info(out)
    assert "effects" not in json.dumps(info.__dict__, default=str)


def test_noise_floors_and_errors(tmp_path: Path) -> None:
    from coach_rig_ros.synth.synthesize import add_noise
    from coach_rig_ros.timehistory import TimeHistory

    th = TimeHistory(("ACFNHZ", "DFAVZ", "FFAVZ", "TCX03_HB"), ("g", "mm", "N", "um/m"), 512.0,
                     np.zeros((20000, 4)))
    n = add_noise(th, NoiseConfig(floors={"acceleration": 0.002, "stroke": 0.1, "force": 30.0,
                                          "strain": 1.0}, channels={"FFAVZ": 5.0}), seed=1)
    np.testing.assert_allclose(np.std(n.data, axis=0), [0.002, 0.1, 5.0, 1.0], rtol=0.03)
    np.testing.assert_array_equal(add_noise(th, NoiseConfig(), 1).data,
                                  add_noise(th, NoiseConfig(), 1).data)
    synthesize(tmp_path / "x", duration_s=0.5, model_spec=SPEC)
    with pytest.raises(SynthError, match="already exists"):
        synthesize(tmp_path / "x", duration_s=0.5, model_spec=SPEC)
    with pytest.raises(SynthError, match="duration_s"):
        synthesize(tmp_path / "y", duration_s=0.0, model_spec=SPEC)
    with pytest.raises(SynthError, match="truth sidecar"):
        read_truth(tmp_path / "nothing")


def test_cli_verb_writes_a_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import argparse

    from coach_rig_ros.synth.cli import register

    p = argparse.ArgumentParser(prog="coach-rig")
    register(p.add_subparsers(dest="verb"))
    out = tmp_path / "cli_bag"
    a = p.parse_args(["synthesize", "--out", str(out), "--duration", "0.5", "--seed", "2",
                      "--speed", "30", "--effect", "damper:rebound=0.6", "--element-length",
                      "1.0", "--cb-modes", "60"])
    assert a.func(a) == 0
    assert "1 hidden effect" in capsys.readouterr().out
    truth = read_truth(out)
    assert truth.speed_kmh == 30.0 and truth.seed == 2
    assert truth.effects == (make_effect("damper", rebound=0.6),)
    assert read_bag(out).n_samples == 256
