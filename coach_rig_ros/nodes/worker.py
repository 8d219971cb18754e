"""``worker`` node: runs independent evaluations (DOE runs) for a pool, one at a time.

Offers ``~/evaluate`` (``coach_rig_msgs/srv/Command``: ``command`` = task name of
:mod:`coach_rig_ros.tasks`, ``argument_json`` = its arguments; the reply's ``result_json`` is
the task's result). Workers in different namespaces (``--ros-args -r __ns:=/w1``) on one or
several hosts of a DDS domain form a pool (:class:`coach_rig_ros.nodes.pool.DDSPool`).

Liveliness is DDS's own: the worker owns a publisher on ``~/alive`` with AUTOMATIC liveliness
and a short lease, asserted by the DDS participant even while a task keeps the node busy; a
killed worker's lease expires and the pool reassigns its run.
"""

from __future__ import annotations

import json
import time
import traceback
from typing import Any

from coach_rig_msgs.srv import Command
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rclpy.qos import LivelinessPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.nodes.common import Param, ShellNode, declare, node_main
from coach_rig_ros.tasks import run_task

PARAMS = (
    Param("lease_s", 2.0, "DDS liveliness lease of ~/alive [s]: a dead worker is detected "
                          "after about this long"),
)


def alive_qos(lease_s: float) -> QoSProfile:
    """QoS of the ``~/alive`` topic (publisher and the pool's subscription must match)."""
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      liveliness=LivelinessPolicy.AUTOMATIC,
                      liveliness_lease_duration=Duration(seconds=lease_s))


class WorkerNode(ShellNode):
    def __init__(self, overrides: dict[str, Any], **node_kwargs: Any) -> None:
        super().__init__("worker", parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()], **node_kwargs)
        self.cfg = declare(self, PARAMS)
        self.alive = self.create_publisher(String, "~/alive", alive_qos(self.cfg["lease_s"]))
        self.alive.publish(String(data=json.dumps({"started": time.time()})))
        self.create_service(Command, "~/evaluate", self._on_evaluate)
        self.runs = 0

    def _on_evaluate(self, req: Command.Request, resp: Command.Response) -> Command.Response:
        t0 = time.perf_counter()
        try:
            args = json.loads(req.argument_json) if req.argument_json else {}
            result = run_task(req.command, args)
            resp.result_json = json.dumps(result)
            resp.success = True
            resp.message = f"{req.command} in {time.perf_counter() - t0:.2f} s"
        except CoachRigError as exc:
            resp.success, resp.message = False, f"{req.command}: {exc}"
        except Exception as exc:
            resp.success = False
            resp.message = (f"{req.command}: {type(exc).__name__}: {exc}\n"
                            f"{traceback.format_exc(limit=5)}")
        self.runs += 1
        return resp


NODE_CLASS = WorkerNode


def main(argv: list[str] | None = None) -> int:
    return node_main(WorkerNode, "worker", __doc__.split("\n\n")[0], PARAMS, argv)


if __name__ == "__main__":
    raise SystemExit(main())
