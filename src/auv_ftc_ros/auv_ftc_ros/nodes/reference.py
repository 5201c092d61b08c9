"""``reference`` node: the reference trajectory ``eta_d`` with its derivatives (Assumption 3).

On every ``/clock`` tick it publishes the sample for that time (if not yet sent) and the one a
control period ahead, so the controller already holds the reference when the next odometry
arrives: the reference never sits on the lock-step critical path.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node

from auv_ftc_ros.builders.node_params import reference_specs
from auv_ftc_ros.builders.scenario import build_trajectory, node_params
from auv_msgs_py import contract
from auv_msgs_py.cdr import pack_reference, unpack_clock
from auv_msgs_py.lifecycle import destroyed_on_failure
from auv_msgs_py.node_tools import (
    SourceGuard,
    declare,
    diagnostics_publisher,
    publisher,
    run,
    subscription,
)
from auv_msgs_py.timebase import period_ns, seconds


class ReferenceNode(Node):
    """Publishes ``/auv/reference`` driven by ``/clock``."""

    @destroyed_on_failure
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("reference", **kwargs)
        self.specs = reference_specs()
        vals = declare(self, self.specs)
        self.traj = build_trajectory(node_params("reference", vals))
        self.ts_ns = period_ns(vals["scenario.control_period"], "scenario.control_period")
        self.frame = vals["world_frame"].encode()
        self.pub = publisher(self, contract.REFERENCE)
        # nothing pinned: the guard only says when the writer has matched its readers
        self.guard = SourceGuard(
            self, diagnostics_publisher(self), writers=[(self.pub, contract.REFERENCE)]
        )
        subscription(self, contract.CLOCK, self._on_clock)  # unpinned, as rclpy's time source
        self._sent = -1
        self._last_clock = -1

    def _publish(self, ns: int) -> None:
        s = self.traj.sample(seconds(ns))
        self.pub.publish(pack_reference(ns, s.pos, s.vel, s.acc, self.frame))
        self._sent = ns

    def _on_clock(self, data: bytes) -> None:
        ns = unpack_clock(data)
        if not self.guard.started:
            self.guard.run_started()
        repeat = ns == self._last_clock  # the plant resent a sample: resend its references
        self._last_clock = ns
        if ns > self._sent or repeat:
            self._publish(ns)
        if ns + self.ts_ns > self._sent or repeat:
            self._publish(ns + self.ts_ns)


def main(args: list[str] | None = None) -> int:
    """``ros2 run auv_ftc_ros reference``."""
    return run(ReferenceNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
