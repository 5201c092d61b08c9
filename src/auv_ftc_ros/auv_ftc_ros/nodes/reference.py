"""``reference`` node: the reference trajectory ``eta_d`` with its derivatives (Assumption 3).

On every ``/clock`` tick it publishes the sample for that time (if not yet sent) and the one a
control period ahead, so the controller already holds the reference when the next odometry
arrives: the reference never sits on the lock-step critical path.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node

from auv_ftc_ros.core.trajectories import TRAJECTORY_TYPES
from auv_ftc_ros.scenario import Params, build_trajectory
from auv_msgs_py import contract as c
from auv_msgs_py.cdr import pack_reference, unpack_clock
from auv_msgs_py.node_tools import SCENARIO_SPECS, ParamSpec, declare, run
from auv_msgs_py.timebase import period_ns, seconds


def reference_specs() -> list[ParamSpec]:
    """Every parameter of the reference (all structural: read-only)."""
    ro = {"read_only": True}
    return [
        *SCENARIO_SPECS,
        ParamSpec("world_frame", c.DEFAULT_WORLD_FRAME, "frame id of eta_d", **ro),
        ParamSpec("trajectory.type", "circle", f"one of {', '.join(TRAJECTORY_TYPES)}", **ro),
        ParamSpec("trajectory.circle.radius", 100.0, "circle radius (m)", **ro),
        ParamSpec("trajectory.circle.omega", 0.06283185307179587, "angular rate (rad/s)", **ro),
        ParamSpec("trajectory.circle.center", [0.0, 0.0], "centre (m)", **ro),
        ParamSpec("trajectory.circle.phase", 0.0, "phase (rad)", **ro),
        ParamSpec("trajectory.line.start", [0.0, 0.0], "start point (m)", **ro),
        ParamSpec("trajectory.line.heading", 0.0, "direction (rad, ENU)", **ro),
        ParamSpec("trajectory.line.speed", 2.0, "speed (m/s)", **ro),
        ParamSpec("trajectory.lemniscate.a", 100.0, "x amplitude (m)", **ro),
        ParamSpec("trajectory.lemniscate.b", 60.0, "y amplitude (m)", **ro),
        ParamSpec("trajectory.lemniscate.omega", 0.06283185307179587, "rate (rad/s)", **ro),
        ParamSpec("trajectory.lemniscate.center", [0.0, 0.0], "centre (m)", **ro),
        ParamSpec(
            "trajectory.waypoints.points", [0.0, 0.0, 50.0, 0.0], "x0, y0, x1, y1, ... (m)", **ro
        ),
        ParamSpec("trajectory.waypoints.speed", 2.0, "nominal speed (m/s)", **ro),
    ]


class ReferenceNode(Node):
    """Publishes ``/auv/reference`` driven by ``/clock``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("reference", **kwargs)
        self.specs = reference_specs()
        vals = declare(self, self.specs)
        self.traj = build_trajectory(Params("reference", vals))
        self.ts_ns = period_ns(vals["scenario.control_period"], "scenario.control_period")
        self.frame = vals["world_frame"].encode()
        self.pub = self.create_publisher(c.REFERENCE.msg_type, c.REFERENCE.name, c.REFERENCE.qos)
        self.create_subscription(
            c.CLOCK.msg_type, c.CLOCK.name, self._on_clock, c.CLOCK.qos, raw=True
        )
        self._sent = -1
        self._last_clock = -1

    def _publish(self, ns: int) -> None:
        s = self.traj.sample(seconds(ns))
        self.pub.publish(pack_reference(ns, s.pos, s.vel, s.acc, self.frame))
        self._sent = ns

    def _on_clock(self, data: bytes) -> None:
        ns = unpack_clock(data)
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
