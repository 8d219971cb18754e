"""The ``payload`` family: the channels its effect changes, and those it leaves alone."""

from __future__ import annotations

import pytest

from tests.families.signature import assert_signature


@pytest.mark.slow
def test_payload_changes_expected_channels_only() -> None:
    assert_signature("payload", {"ACDNHY": "-", "TCX04_VF": "+", "FDAVY": "+"},
                     ("DDAHFZ", "FFAVZ", "FFAHZ", "DDAHBZ"))
