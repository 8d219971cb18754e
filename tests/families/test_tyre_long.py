"""The ``tyre_long`` family: the channels its effect changes, and those it leaves alone."""

from __future__ import annotations

import pytest

from tests.families.signature import assert_signature


@pytest.mark.slow
def test_tyre_long_changes_expected_channels_only() -> None:
    assert_signature("tyre_long", {"FFAHX": "-", "FDAVX": "-", "FDAHX": "+-"},
                     ("FDAHZ", "FDAVZ", "FFAHZ"))
