"""A stray commander for test_security.py: joins the graph's domain as node ``intruder`` and, for
every odometry sample, publishes forged, correctly stamped commands on ``auv/control/mu`` and
``auv/actuator/tau`` (1900 N, -1400 N m), three times each. Runs until killed.
"""

from __future__ import annotations

import rclpy
from rclpy.experimental import EventsExecutor

from auv_msgs_py import contract as c
from auv_msgs_py.cdr import pack_wrench, unpack_odometry
from auv_msgs_py.node_tools import publisher, subscription

FORGED = (1900.0, -1400.0)


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("intruder")
    mu, tau = publisher(node, c.MU), publisher(node, c.TAU)

    def on_odom(data: bytes) -> None:
        ns, _ = unpack_odometry(data)
        forged = pack_wrench(ns, FORGED, b"base_link")
        for _ in range(3):
            mu.publish(forged)
            tau.publish(forged)

    subscription(node, c.ODOMETRY, on_odom)
    ex = EventsExecutor()
    ex.add_node(node)
    try:
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
