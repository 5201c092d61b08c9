"""How the contract represents a heading: a yaw quaternion (pure math, no rclpy).

Both functions take the trigonometry they compute with (``math``'s by default), so the batch
engine runs the same arithmetic on arrays over runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any


def quaternion_from_yaw(
    psi: Any, sin: Callable[[Any], Any] = math.sin, cos: Callable[[Any], Any] = math.cos
) -> tuple[Any, Any, Any, Any]:
    """``(x, y, z, w)`` of a rotation by ``psi`` about z (how odometry carries the heading)."""
    return (0.0, 0.0, sin(0.5 * psi), cos(0.5 * psi))


def yaw_from_quaternion(
    x: Any, y: Any, z: Any, w: Any, atan2: Callable[[Any, Any], Any] = math.atan2
) -> Any:
    """Yaw of a unit quaternion (ZYX convention), in (-pi, pi]."""
    return atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
