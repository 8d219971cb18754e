"""Shared test set-up: DDS isolation (localhost discovery, a private domain per test run)."""

from __future__ import annotations

import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
# Every test run gets its own ROS_DOMAIN_ID unless one is set, so parallel runs never cross.
# Domains <= 100 keep Fast DDS's ports (7400 + 250 * domain + ...) below Linux's ephemeral port
# range (32768+), where they could collide with other sockets.
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
