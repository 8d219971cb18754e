"""The ``damper`` family: the channels its effect changes, and those it leaves alone."""

from __future__ import annotations

import pytest

from tests.families.signature import assert_signature


@pytest.mark.slow
def test_damper_changes_expected_channels_only() -> None:
    # the dampers act on the sprung-mass modes everywhere; above the wheel hop the body's
    # vertical accelerations barely see them
    assert_signature("damper", {"DDAHBZ": "+", "DFAVZ": "+", "FFAVX": "+"},
                     ("ACFNHZ@20-45", "ACDNVZ@20-45", "ACBOVZ@20-45", "FDAHZ@3-8"))
