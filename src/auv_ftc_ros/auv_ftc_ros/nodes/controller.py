"""``controller`` node: the fxtnn law (19)-(29), the baseline or open loop, over DDS.

Subscribes ``/auv/odometry`` and ``/auv/reference``, pairs them by stamp, calls the core
controller once per sample and publishes ``mu`` (``/auv/control/mu``) and its internals. Gains
and options are live parameters (validated against (50), (51) and the option ranges); the
adaptive estimates are kept across a change. ``type``, ``variant`` and ``nodes`` are read-only.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node

from auv_ftc_ros.builders.node_params import controller_specs
from auv_ftc_ros.builders.scenario import build_controller, node_params
from auv_ftc_ros.core.controllers.base import Controller
from auv_ftc_ros.core.trajectories import RefSample
from auv_msgs_py import contract
from auv_msgs_py.cdr import pack_labelled, pack_wrench, unpack_odometry, unpack_reference
from auv_msgs_py.errors import SimulationDiverged
from auv_msgs_py.lifecycle import destroyed_on_failure
from auv_msgs_py.node_tools import (
    LEVEL_ERROR,
    SourceGuard,
    declare,
    diagnostic,
    diagnostics_publisher,
    publisher,
    run,
    validator,
    values,
)
from auv_msgs_py.timebase import seconds


def _build(vals: dict[str, Any]) -> Controller:
    return build_controller(node_params("controller", vals), vals["scenario.control_period"])


class ControllerNode(Node):
    """The controller (see module docstring)."""

    @destroyed_on_failure
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("controller", **kwargs)
        # the option defaults follow the variant: declare it first, then the rest
        first = [s for s in controller_specs() if s.name == "variant"]
        vals = declare(self, first)
        rest = [s for s in controller_specs(vals["variant"]) if s.name != "variant"]
        vals.update(declare(self, rest))
        self.specs = first + rest
        self.ctl = _build(vals)  # raises with the reason on a bad parameter
        self.frame = vals["body_frame"].encode()
        self.add_on_set_parameters_callback(validator(self, self.specs, _build))
        self.add_post_set_parameters_callback(self._on_changed)
        self.pub_mu = publisher(self, contract.MU)
        self.pub_int = publisher(self, contract.INTERNALS)
        self.pub_diag = diagnostics_publisher(self)
        # odometry from the plant only, the reference from the reference
        self.guard = SourceGuard(
            self,
            self.pub_diag,
            vals["security.resolve_timeout"],
            [(self.pub_mu, contract.MU), (self.pub_int, contract.INTERNALS)],
        )
        self.guard.subscribe(contract.ODOMETRY, self._on_odom)
        self.guard.subscribe(contract.REFERENCE, self._on_ref)
        self._refs: dict[int, RefSample] = {}
        self._odom: dict[int, list[float]] = {}
        self.diverged = False
        self._done_ns = -1

    def _on_changed(self, params: list[Any]) -> None:
        self.ctl.retune(_build(values(self, self.specs)))
        self.get_logger().info(f"retuned: {', '.join(sorted(p.name for p in params))}")

    def _on_ref(self, data: bytes) -> None:
        ns, pos, vel, acc = unpack_reference(data)
        self._refs[ns] = RefSample(pos, vel, acc)
        if ns in self._odom:
            self._step(ns, self._odom.pop(ns))

    def _on_odom(self, data: bytes) -> None:
        ns, state = unpack_odometry(data)
        if ns in self._refs:
            self._step(ns, state)
        else:
            self._odom[ns] = state  # the reference for this stamp is on its way

    def _step(self, ns: int, state: list[float]) -> None:
        ref = self._refs.pop(ns)
        for old in [k for k in self._refs if k < ns]:
            del self._refs[old]
        if self.diverged:
            return
        if ns <= self._done_ns:  # a resent sample: mu went out already (the channel repeats tau)
            return
        self._done_ns = ns
        try:
            out = self.ctl.compute(seconds(ns), state, ref)
        except SimulationDiverged as exc:
            self.diverged = True
            self.get_logger().error(str(exc))
            self.pub_diag.publish(
                diagnostic(self, LEVEL_ERROR, f"diverged: {exc.detail}", {"t": exc.t}, ns)
            )
            return
        self.pub_mu.publish(pack_wrench(ns, out.mu, self.frame))
        self.pub_int.publish(pack_labelled(*contract.internals_message(seconds(ns), out.internals)))


def main(args: list[str] | None = None) -> int:
    """``ros2 run auv_ftc_ros controller``."""
    return run(ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
