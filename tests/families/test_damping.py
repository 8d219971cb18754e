"""The ``damping`` family: the channels its effect changes, and those it leaves alone."""

from __future__ import annotations

import pytest

from tests.families.signature import assert_signature


@pytest.mark.slow
def test_damping_changes_expected_channels_only() -> None:
    assert_signature("damping", {"TCX09_BAK": "-", "ACFOHY": "-", "ACFOHX": "-", "ACBNVY": "-"},
                     ("FDAHZ", "FFAHZ", "DDAHFZ", "DDAHBZ"))
