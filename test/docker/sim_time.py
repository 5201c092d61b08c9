"""Run inside a container of the graph (``python - SECONDS < sim_time.py``): wait until the
graph's ``/clock`` has advanced ``SECONDS`` of simulated time past the first stamp seen, then
print the simulated time reached. The tests wait for simulated time, never for wall time.
"""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

from auv_msgs_py import contract
from auv_msgs_py.cdr import unpack_clock
from auv_msgs_py.node_tools import subscription


def main() -> None:
    seconds = float(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node("sim_time_waiter")
    stamps: list[float] = []
    subscription(node, contract.CLOCK, lambda data: stamps.append(unpack_clock(data) / 1e9))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 600.0
    while time.monotonic() < deadline and not (stamps and stamps[-1] - stamps[0] >= seconds):
        executor.spin_once(timeout_sec=0.1)
    if not stamps or stamps[-1] - stamps[0] < seconds:
        sys.exit(f"simulated time did not advance {seconds} s: {stamps[-1:] or 'no /clock'}")
    print(stamps[-1])
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
