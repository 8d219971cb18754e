"""Mode truncation study: more retained modes change the high-frequency responses, not the
rigid-body band."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from coach_rig_ros.cli import main
from coach_rig_ros.signals.bands import DEFAULT_BANDS


def test_truncation_changes_structural_bands_only(tmp_path: Path) -> None:
    assert main(["study", "modes", "--modes", "20,40,80", "--out", str(tmp_path),
                 "--duration", "20", "--element-length", "1.0"]) == 0
    doc = json.loads((tmp_path / "modes_study.json").read_text())
    cut = [v["cutoff_hz"] for v in doc["variants"]]
    assert cut == sorted(cut) and cut[-1] > cut[0] + 10
    assert [b[0] for b in doc["bands"]] == [b[0] for b in DEFAULT_BANDS]
    ratios = np.array([doc["energy_ratio"][n] for n in doc["energy_ratio"]
                       if n.startswith("AC")], dtype=float)  # (channels, variants, bands)
    dev = np.abs(np.log10(ratios[:, 0, :]))  # coarsest body (modes to ~20 Hz) vs the richest
    # 0-3 Hz (rigid body on the suspension) hardly depends on the body modes (median < 10 %
    # energy) ...
    assert np.median(dev[:, 0]) < 0.04
    # ... the 20-45 Hz band does: median > 1.5x energy, worst channel > 4x
    assert np.median(dev[:, 4]) > 0.18 and dev[:, 4].max() > 0.6
    assert np.median(dev[:, 4]) > 4 * np.median(dev[:, 0])
    assert (tmp_path / "modes_study.png").stat().st_size > 10_000
    assert doc["most_affected"][0].startswith("AC")
