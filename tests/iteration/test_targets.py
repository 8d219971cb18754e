"""Which channels the iteration aims at (iteration/plants.py ``select_targets``): one rule for
the CLI, the iteration node's parameter and its action goals."""

from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.channels import load_catalog
from coach_rig_ros.iteration.plants import PlantError, select_targets
from coach_rig_ros.rig.layout import load_layout
from coach_rig_ros.timehistory import TimeHistory


def _bag(names: tuple[str, ...], flat: str = "") -> TimeHistory:
    data = np.random.default_rng(0).standard_normal((256, len(names)))
    if flat:
        data[:, names.index(flat)] = 0.0
    return TimeHistory(names, ("x",) * len(names), 512.0, data, source="m.bag")


def test_empty_selection_is_the_plants_default() -> None:
    cat = load_catalog()
    layout = load_layout("10ch")
    everything = _bag(cat.names)
    vehicle = select_targets(everything, [], "vehicle", layout)
    assert vehicle.names == cat.resolve("accelerations") and len(vehicle.names) == 32
    assert select_targets(everything, "", "vehicle", layout).names == vehicle.names
    rig = select_targets(_bag(layout.names), (), "rig", layout)
    assert rig.names == layout.names
    assert select_targets(_bag(layout.names), "actuators", "rig", layout).names == layout.names
    named = select_targets(everything, ["accelerations", "FFAHX"], "vehicle", layout)
    assert named.names == (*vehicle.names, "FFAHX")


def test_missing_and_flat_targets_are_refused_by_name() -> None:
    cat = load_catalog()
    layout = load_layout("10ch")
    with pytest.raises(PlantError, match=r"m.bag: target channels \['FFAHX'\] not in the bag"):
        select_targets(_bag(cat.resolve("accelerations")), "accelerations,FFAHX", "vehicle",
                       layout)
    with pytest.raises(PlantError, match=r"\['FDAVY'\] are flat or not finite"):
        select_targets(_bag(cat.names, flat="FDAVY"), "accelerations,FDAVY", "vehicle", layout)
    with pytest.raises(PlantError, match="plant must be one of"):
        select_targets(_bag(cat.names), "", "car", layout)
