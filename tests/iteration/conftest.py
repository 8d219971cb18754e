"""Fixtures: the synthetic 3-drive x 6-response plants and iteration configs."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from coach_rig_ros.iteration.noise import NoiseConfig, noise_drive
from coach_rig_ros.iteration.rpc import IterationConfig
from tests.iteration.plants import ModalPlant

FS = 128.0


def iteration_config(**overrides: Any) -> IterationConfig:
    """A fast config for the 128 Hz test plants (short identification, 4 s segments)."""
    base: dict[str, Any] = {
        "n_drives": 3, "sample_rate": FS, "max_iterations": 10, "target_tddi": 1e-3,
        "gain": 0.5, "inverse": {"band": [0.5, 40.0], "epsilon": 1e-4},
        "welch": {"nperseg": 512},
        "noise": {"duration": 120.0, "band": [0.25, 50.0], "rms": [0.2], "spectrum": "white"},
    }
    base.update(overrides)
    return IterationConfig.from_dict(base)


def true_drive(seed: int = 7, duration: float = 60.0) -> np.ndarray:
    """A known band-limited drive whose response is the iteration target."""
    return noise_drive(NoiseConfig(duration=duration, band=(1.0, 30.0), rms=(1.0,), seed=seed,
                                   fade=1.0), 3, FS)


@pytest.fixture(scope="session")
def plant() -> ModalPlant:
    return ModalPlant(FS)
