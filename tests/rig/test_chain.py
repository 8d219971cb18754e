from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.rig.chain import ActuatorChain
from coach_rig_ros.rig.layout import LayoutError, load_layout
from coach_rig_ros.rig.limits import RigLimitError

FS = 512.0


def _drive(n: int = 2048) -> np.ndarray:
    rng = np.random.default_rng(5)
    t = np.arange(n) / FS
    fade = np.minimum(1.0, t / 0.5)[:, None]
    return 0.01 * fade * np.sin(2 * np.pi * rng.uniform(0.5, 5, 10) * t[:, None]
                                + rng.uniform(0, 6, 10))


def test_displacement_chain_block_invariant_and_clean() -> None:
    lay = load_layout("10ch")
    d = _drive()
    whole = ActuatorChain(lay, "displacement", FS).process(d)
    assert whole.report.ok
    np.testing.assert_array_equal(whole.command, d)
    assert whole.force_command.shape == (2048, 0)
    chain = ActuatorChain(lay, "displacement", FS)
    parts = [chain.process(d[s:s + 100]).achieved for s in range(0, 2048, 100)]
    np.testing.assert_array_equal(np.vstack(parts), whole.achieved)
    # the servo follows with a delay of ~2 zeta / w_n (4.5 ms at 50 Hz): up to ~15 % at 5 Hz
    assert np.max(np.abs(whole.achieved - d)) < 0.2 * np.max(np.abs(d))
    assert np.max(np.abs(whole.achieved - d)) > 0.01 * np.max(np.abs(d))


def test_pairwise_splits_force_channels_and_limits_report() -> None:
    lay = load_layout("10ch")
    chain = ActuatorChain(lay, "pairwise", FS)
    assert chain.force_channels == ("RL_X", "RR_X")
    d = _drive()
    d[:, lay.index("RR_X")] = 1500.0  # a force command in N, not a displacement
    d[1000:1010, lay.index("FL_Z")] = 0.3  # beyond the vertical stroke
    out = chain.process(d)
    np.testing.assert_array_equal(out.force_command[:, 1], 1500.0)
    channels = {v.channel for v in out.report.violations}
    assert channels == {"FL_Z"}
    assert out.command.shape == (2048, 8)
    with pytest.raises(RigLimitError, match="FL_Z: stroke"):
        ActuatorChain(lay, "pairwise", FS, strict=True).process(d)
    with pytest.raises(LayoutError, match="samples x 10"):
        chain.process(d[:, :9])
