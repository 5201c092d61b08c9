"""How the contract represents a heading: a yaw quaternion (pure math, no rclpy)."""

from __future__ import annotations

import math


def quaternion_from_yaw(psi: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation by ``psi`` about z (how odometry carries the heading)."""
    return (0.0, 0.0, math.sin(0.5 * psi), math.cos(0.5 * psi))


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw of a unit quaternion (ZYX convention), in (-pi, pi]."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
