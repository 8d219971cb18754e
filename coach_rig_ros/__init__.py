"""coach_rig_ros: full-vehicle virtual durability testing of a coach on a ROS 2 node graph.

Functional core (plain numpy/scipy modules) + thin ROS shells (``coach_rig_ros.nodes``).
Only ``coach_rig_ros.nodes`` and ``coach_rig_ros.graph`` import ``rclpy``.
"""

from __future__ import annotations

__version__ = "0.1.0"
