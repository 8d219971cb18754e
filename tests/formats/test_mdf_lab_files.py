"""The MDF reader on real lab files (sources and licences: tests/data/mdf/README.md)."""

from __future__ import annotations

import numpy as np
import pytest
from asammdf import MDF

from coach_rig_ros.formats.mdf import MdfError, read_mdf, read_mdf_report

from ..lab_data import lab_file

CANAPE_DEMO = ("ASAP2_Demo_V171.mf4",
               "40bb473c464f4ec6eda5f6dfc503b7695f3440031553c89f135298e0b0192be9")
CANEDGE_LOG = ("canedge_00000170.MF4",
               "01a5a7457d552f368b8326b6c1d236644a559614da0efb80a8ab7eb93a4a967a")
TEXT_CHANNELS = {"ASAM.M.SCALAR.UBYTE.VTAB_RANGE_NO_DEFAULT_VALUE": "S21",
                 "ASAM.M.SCALAR.UBYTE.TAB_VERB_NO_DEFAULT_VALUE": "S6",
                 "ASAM.M.SCALAR.UBYTE.VTAB_RANGE_DEFAULT_VALUE": "S21",
                 "ASAM.M.SCALAR.UBYTE.TAB_VERB_DEFAULT_VALUE": "S19",
                 "$CalibrationLog": "S256"}


def test_canape_demo_all_channels() -> None:
    demo = lab_file("mdf", *CANAPE_DEMO)
    res = read_mdf_report(demo, rate=1000.0)
    assert res.history is not None
    names = res.history.names
    with MDF(str(demo)) as mdf:
        aliases = {a for g in mdf.groups for ch in g.channels for a in ch.display_names}
        signal_names = {ch.name for g in mdf.groups for ch in g.channels
                        if ch.channel_type == 0}
    assert len(aliases) == 4 and all(a.startswith("DI.") for a in aliases)  # 5 channels have one
    assert not aliases & set(names)  # display names are not channels of their own
    assert len(names) == 32 and set(names) <= signal_names
    reasons = {s.channel: s.reason for s in res.skipped}
    assert reasons.pop("ASAM.M.SCALAR.UBYTE.HYPERBOLIC") == (
        "50 of 12402 samples are NaN/inf (first at t = 2.13327 s)")
    assert {c: r.split(";")[0] for c, r in reasons.items()} == {
        c: f"text, not numbers (dtype {d}" for c, d in TEXT_CHANNELS.items()}
    assert set(names) | set(TEXT_CHANNELS) | {"ASAM.M.SCALAR.UBYTE.HYPERBOLIC"} == signal_names
    assert np.isfinite(res.history.data).all()
    assert res.history.n_samples == 12300  # 0.1128 ... 12.4128 s: the 10 Hz group's span


def test_canape_demo_named_channels() -> None:
    demo = lab_file("mdf", *CANAPE_DEMO)
    th = read_mdf(demo, ["ASAM.M.SCALAR.UBYTE.RAT_FUNC.DIV_10", "ASAM.M.SCALAR.UBYTE.IDENTICAL"])
    assert th.units == ("km/h", "hours")
    assert th.n_samples == 12402 and abs(th.sample_rate - 1000.0) < 0.01  # CANape's 1 ms task
    with pytest.raises(MdfError, match=r"ASAP2_Demo_V171\.mf4: channel "
                                       r"'ASAM\.M\.SCALAR\.UBYTE\.HYPERBOLIC': 50 of 12402 "
                                       r"samples are NaN/inf"):
        read_mdf(demo, ["ASAM.M.SCALAR.UBYTE.RAT_FUNC.DIV_10", "ASAM.M.SCALAR.UBYTE.HYPERBOLIC"])


def test_canedge_log_is_an_undecoded_bus_log() -> None:
    log = lab_file("mdf", *CANEDGE_LOG)
    with pytest.raises(MdfError, match=r"canedge_00000170\.MF4: undecoded CAN/LIN bus log: it "
                                       r"holds raw bus frames \(channel groups CAN_DataFrame "
                                       r"\(2010 frames\), LIN_Frame \(0 frames\)\), no physical "
                                       r"signals; decode it with the bus's DBC file first"):
        read_mdf(log)
    with pytest.raises(MdfError, match=r"undecoded CAN/LIN bus log"):
        read_mdf(log, ["LIN_Frame.BusChannel"])  # the channel the old reader stumbled on
