"""DDS environment defaults, applied before rclpy starts (no rclpy import here).

* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless the user set it: nothing is discoverable
  beyond this machine by default. (``ROS_LOCALHOST_ONLY`` is ignored by ROS 2 Kilted.) To let a
  worker pool span hosts, set ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (or ``SYSTEM_DEFAULT``)
  and the same ``ROS_DOMAIN_ID`` on every host.
* ``RMW_IMPLEMENTATION=rmw_fastrtps_cpp`` unless set (the only RMW the wheels ship).
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping


def apply_defaults(env: MutableMapping[str, str] | None = None,
                   domain_id: int | None = None) -> MutableMapping[str, str]:
    """Set the DDS defaults in ``env`` (default ``os.environ``); returns it."""
    e = os.environ if env is None else env
    e.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    e.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    if domain_id is not None:
        # Fast DDS uses ports 7400 + 250 * domain + ...: above ~101 they enter Linux's
        # ephemeral range and may collide with other sockets.
        if not 0 <= domain_id <= 101:
            raise ValueError(f"ROS_DOMAIN_ID must be 0..101, got {domain_id}")
        e["ROS_DOMAIN_ID"] = str(domain_id)
    return e
