"""The ``modes`` family: the channels its effect changes, and those it leaves alone."""

from __future__ import annotations

import pytest

from tests.families.signature import assert_signature


@pytest.mark.slow
def test_modes_changes_expected_channels_only() -> None:
    assert_signature("modes", {"TCX09_BAK": "+", "ACBOVY": "+", "TCX03_HB": "+"},
                     ("FFAVZ", "FDAVZ", "FFAHX", "FDAHZ"))
