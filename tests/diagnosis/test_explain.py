"""explain(): fit all hypotheses, select the cause; config file; parallel equals serial."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from coach_rig_ros.config import ConfigError
from coach_rig_ros.diagnosis.config import (
    DiagnosisConfig,
    diagnosis_config_from_dict,
    load_diagnosis_config,
)
from coach_rig_ros.diagnosis.explain import explain
from coach_rig_ros.diagnosis.selection import NONE
from coach_rig_ros.diagnosis.sensitivity import SensitivityError
from tests.diagnosis.synthetic import FAMILIES, T, family_hypothesis, pair_hypothesis


def _obs(seed: int, step: float = 0.0, decay: float = 0.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (0.1 * rng.standard_normal(T.size) + FAMILIES["step"][2](np.array([step]))
            + FAMILIES["decay"][2](np.array([decay, 0.15])))


def _singles(obs: np.ndarray) -> list:
    return [family_hypothesis(n, obs) for n in FAMILIES]


def test_explain_names_cause_with_fitted_parameters() -> None:
    obs = _obs(1, decay=0.3)
    ex = explain(obs, _singles(obs), methods={"decay": "ccf"})
    assert ex.cause == "decay"
    f = ex.cause_fit
    assert f is not None and f.method == "ccf"
    d = json.loads(json.dumps(ex.to_dict(), allow_nan=False))
    assert d["cause"] == "decay" and len(d["fits"]) == 4
    assert d["selection"]["candidates"][0]["name"] == NONE


def test_explain_pairs_and_noise() -> None:
    obs = _obs(2, step=0.15, decay=0.3)
    pairs = [pair_hypothesis("decay", "step", obs), pair_hypothesis("bump", "step", obs)]
    assert explain(obs, _singles(obs), pairs).cause == "decay+step"
    noise = _obs(3)
    ex = explain(noise, _singles(noise))
    assert ex.cause == NONE and ex.cause_fit is None


def test_explain_thread_pool_identical() -> None:
    obs = _obs(4, step=0.15)
    cfg = DiagnosisConfig(method="ccf")
    serial = explain(obs, _singles(obs), config=cfg)
    with ThreadPoolExecutor(2) as pool:
        par = explain(obs, _singles(obs), config=cfg, map_fn=pool.map)
    assert serial.to_dict() == par.to_dict()


def test_explain_errors() -> None:
    obs = _obs(5)
    with pytest.raises(SensitivityError, match=r"unknown hypotheses \['nope'\]"):
        explain(obs, _singles(obs), methods={"nope": "lsq"})
    with pytest.raises(SensitivityError, match="returns 120 residuals, the nominal vector has 3"):
        explain(obs[:3], _singles(obs))


def test_bundled_config_and_rejections(tmp_path: Path) -> None:
    cfg = load_diagnosis_config()
    assert cfg == DiagnosisConfig()          # the file documents the defaults
    # the window median goes with the model-form budget; noise-only weights take the record's
    assert cfg.discrepancy.band_ratio == "window_median"
    assert diagnosis_config_from_dict({"budget": {"members": 0}}).discrepancy.band_ratio \
        == "record"
    bad = tmp_path / "d.yaml"
    bad.write_text("diagnosis:\n  selection: {criterion: aic}\n")
    with pytest.raises(ConfigError, match=r"d\.yaml: diagnosis\.selection\.criterion"):
        load_diagnosis_config(bad)
    with pytest.raises(ConfigError, match=r"unknown key diagnosis\.lsq\.steps"):
        diagnosis_config_from_dict({"lsq": {"steps": 1}})
    with pytest.raises(ConfigError, match=r"ccf\.shrink must be in"):
        diagnosis_config_from_dict({"ccf": {"shrink": 1.5}})
