"""``simulator`` node: the flexible-body coach driven at its spindles by the rig.

Subscribes to actuated spindle motion (``/rig/spindle``, rig actuator channels [m]; in pairwise
control the force actuators' channels are force commands [N], closed inside the integration by
:func:`coach_rig_ros.simulation.configure_force_control` at the start of each run), integrates
block by block (HHT-alpha with sub-steps, state carried between blocks, reset at the start of
every run) and publishes every sensor channel of the catalog on ``/coach/sensors`` (one block
out per block in, same ``seq``/``first_sample``/``run_id``) and, with ``publish_clock``,
``/clock`` (simulation time; off by default -- one clock owner per graph, the replay).
The model is built by :func:`coach_rig_ros.simulation.build_simulator` from the same spec as
``coach-rig simulate``, so both give identical numbers; with ``effects`` (e.g. the cause a
diagnosis named) by :func:`coach_rig_ros.synth.truth.extended_simulator`, as ``coach-rig
iterate --effect``. A divergence of the integration
(:class:`~coach_rig_ros.simulation.SimulationDivergence`: NaN/Inf, Newton non-convergence,
runaway energy) publishes nothing for that block and stops the node with exit code 4 and a
message naming topic, seq, block sample and dof / row / channel. ``~/command``: ``reset``
(rebuild with ``{"damping": ..., "cb_modes": ...}`` changes between runs; refused, with the
reason, while a run is in progress) and ``info``.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from coach_rig_msgs.msg import ChannelBlock
from coach_rig_msgs.srv import Command
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from coach_rig_ros.blocks import Block, RunStream
from coach_rig_ros.channels import load_catalog
from coach_rig_ros.errors import ExitCode
from coach_rig_ros.nodes.common import (
    BLOCK_QOS,
    CONTROL_QOS,
    GatedPublisher,
    Param,
    ShellNode,
    block_to_ros,
    declare,
    node_main,
    ros_to_block,
)
from coach_rig_ros.simulation import (
    ModelSpec,
    SimulationDivergence,
    SimulationError,
    configure_force_control,
    parse_damping,
    rig_inputs_for,
    rig_to_spindle,
)
from coach_rig_ros.synth.truth import extended_simulator, parse_effects_text
from coach_rig_ros.timehistory import TimeHistory

PARAMS = (
    Param("min_subscribers", 1, "hold outputs until this many subscribers are matched "
                                "(no block lost to a late-joining downstream node)"),
    Param("body_config", "", "body YAML (empty = bundled config/body.yaml)"),
    Param("element_length", 0.0, "mesh size [m] (0 = the body config's)"),
    Param("cb_modes", ModelSpec().cb_modes,
          "fixed-interface normal modes of the Craig-Bampton body"),
    Param("damping", "adams_default", "body damping law: adams_default | thesis_step | "
                                      "thesis_nested_if | a constant ratio"),
    Param("effects", "", "model extensions, e.g. the cause a diagnosis named: effect text "
                         "forms FAMILY:PARAM=VALUE,... joined by ';' (empty = the nominal "
                         "model)"),
    Param("vehicle_config", "", "vehicle YAML (empty = bundled config/vehicle.yaml)"),
    Param("cache_dir", "", "reduction cache directory (empty = user cache)"),
    Param("rig_layout", "", "rig layout whose spindle directions are driven, e.g. 11ch "
                            "(empty = the vehicle config's rig.inputs)"),
    Param("spindle_topic", "/rig/spindle", "input: actuated spindle motion"),
    Param("sensors_topic", "/coach/sensors", "output: every sensor channel"),
    Param("publish_clock", False, "publish /clock with the simulation time (off by default: "
                                  "the graph's time source, the replay, owns /clock; on only "
                                  "in a graph without a replay)"),
)


def spec_from(cfg: dict[str, Any]) -> ModelSpec:
    return ModelSpec(body_config=cfg["body_config"] or None,
                     element_length=cfg["element_length"] or None,
                     cb_modes=int(cfg["cb_modes"]), damping=parse_damping(cfg["damping"]),
                     vehicle_config=cfg["vehicle_config"] or None,
                     cache_dir=cfg["cache_dir"] or None,
                     rig_inputs=(rig_inputs_for(cfg["rig_layout"], cfg["vehicle_config"] or None)
                                 if cfg["rig_layout"] else None))


class SimulatorNode(ShellNode):
    def __init__(self, overrides: dict[str, Any], **node_kwargs: Any) -> None:
        super().__init__("simulator", parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()], **node_kwargs)
        self.cfg = declare(self, PARAMS)
        self.spec = spec_from(self.cfg)
        self.effects = parse_effects_text(self.cfg["effects"])
        self._build()
        self.stream = RunStream(f"topic {self.cfg['spindle_topic']}")
        self.pub = GatedPublisher(self, ChannelBlock, self.cfg["sensors_topic"], BLOCK_QOS,
                                  int(self.cfg["min_subscribers"]))
        self.clock_pub = (self.create_publisher(Clock, "/clock", CONTROL_QOS)
                          if self.cfg["publish_clock"] else None)
        self.create_subscription(ChannelBlock, self.cfg["spindle_topic"], self._on_spindle,
                                 BLOCK_QOS)
        self.create_service(Command, "~/command", self._on_command)

    def _build(self) -> None:
        self.sim = extended_simulator(self.spec, self.effects)
        sensors = self.sim.sensors
        if sensors is None:
            raise SimulationError("simulator: the model has no sensors")
        self.names = tuple(sensors.names)
        cat = load_catalog()
        self.units = tuple(cat[n].unit for n in self.names)
        self.get_logger().info(f"simulator: {self.sim.assembly.n_dof} dof, inputs "
                               f"{', '.join(self.sim.assembly.input_names)}, "
                               f"{len(self.names)} channels")

    def _on_spindle(self, msg: ChannelBlock) -> None:
        where = f"topic {self.cfg['spindle_topic']}"
        try:
            block = ros_to_block(msg, where)
            data, new_run = self.stream.accept(block)  # seq, samples, run, channels, NaN
            if new_run:
                configure_force_control(self.sim, tuple(block.names), tuple(block.units))
                self.sim.reset()
            th = TimeHistory(block.names, block.units, block.sample_rate, data, source=where)
            y = self.sim.step_block(rig_to_spindle(th, tuple(self.sim.assembly.input_names),
                                                   self.sim.force_inputs))
        except SimulationDivergence as exc:
            self.finish(ExitCode.DIVERGED, f"simulator: {where} seq {msg.seq} run "
                           f"{msg.run_id!r}: {exc} (nothing published for this block)")
            return
        except Exception as exc:
            self.finish(ExitCode.BAD_INPUT, f"simulator: {exc}")
            return
        self.pub.publish(block_to_ros(Block(block.seq, block.first_sample, block.sample_rate,
                                            self.names, self.units, y, block.stamp_ns,
                                            block.run_id, block.end_of_run)))
        if self.clock_pub is not None:
            c = Clock()
            t_ns = round((block.first_sample + block.samples) / block.sample_rate * 1e9)
            c.clock.sec, c.clock.nanosec = divmod(t_ns, 1_000_000_000)
            self.clock_pub.publish(c)

    def _on_command(self, req: Command.Request, resp: Command.Response) -> Command.Response:
        try:
            run = self.stream.checker
            if req.command == "reset" and run is not None and not run.finished:
                resp.success, resp.message = False, (
                    f"reset refused: run {run.run_id!r} is in progress (next block seq "
                    f"{run.n_blocks}); send it between runs (after a block with end_of_run)")
                return resp
            if req.command == "reset":
                changes = json.loads(req.argument_json) if req.argument_json else {}
                self.spec = dataclasses.replace(self.spec, **changes)
                self._build()
                self.stream.checker = None
                resp.message = f"rebuilt: {self.spec}"
            elif req.command == "info":
                resp.result_json = json.dumps({"spec": dataclasses.asdict(self.spec),
                                               "dof": int(self.sim.assembly.n_dof),
                                               "channels": list(self.names)})
                resp.message = "ok"
            else:
                resp.success, resp.message = False, (f"unknown command {req.command!r} "
                                                     "(known: reset, info)")
                return resp
        except (TypeError, ValueError, KeyError) as exc:
            resp.success, resp.message = False, f"{req.command}: {exc}"
            return resp
        resp.success = True
        return resp


NODE_CLASS = SimulatorNode


def main(argv: list[str] | None = None) -> int:
    return node_main(SimulatorNode, "simulator", __doc__.split("\n\n")[0], PARAMS, argv)


if __name__ == "__main__":
    raise SystemExit(main())
