"""The vehicle state as every part of the graph names and measures it (plain Python).

The plant, the offline loop and the nodes share this module, so the controller is fed the same
numbers whichever way a run is made.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from auv_msgs_py.frames import quaternion_from_yaw, yaw_from_quaternion

STATE_NAMES = ("x", "y", "psi", "u", "v", "r")  # m, m, rad, m/s, m/s, rad/s


def measured_state(state: Sequence[float]) -> list[float]:
    """The state as a controller sees it through ``nav_msgs/Odometry``.

    The heading goes through the quaternion and back, so it is wrapped to (-pi, pi] and carries
    the round trip's last-bit rounding. The offline loop and the ROS nodes both measure through
    this function, so they feed the controller bit-identical numbers.
    """
    x, y, psi, u, v, r = state
    return [
        float(x),
        float(y),
        yaw_from_quaternion(*quaternion_from_yaw(float(psi))),
        float(u),
        float(v),
        float(r),
    ]


def hand_point(x: Any, y: Any, cos_psi: Any, sin_psi: Any, l: Any) -> tuple[Any, Any]:
    """The AUV's output of eq. (8), ``eta1 = (x + l cos psi, y + l sin psi)``: the point ``l``
    ahead of the origin along the heading, the one every law and metric tracks.

    Takes the heading's cosine and sine (each law has them at hand); floats for one run, arrays
    over the runs for a batch. A negative ``l`` walks back from the point to the origin.
    """
    return x + l * cos_psi, y + l * sin_psi
