"""Actuator dead zone, eqs. (11)-(14), with separate right/left slopes per channel.

The paper uses one slope ``a`` per channel; a real thruster often has different gains forward
and reverse, so this module takes ``a_right`` (J >= b_A) and ``a_left`` (J <= b_P). With
``a_right == a_left == a`` it is exactly (11).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from auv_ftc_ros.core.ops import SCALAR, Ops
from auv_msgs_py.params import param


@dataclass(frozen=True)
class DeadZone:
    """One channel of eq. (11): ``a_R (J - b_A)`` for ``J >= b_A``, 0 in between,
    ``a_L (J - b_P)`` for ``J <= b_P``. Requires ``b_P <= b_A`` and positive slopes.

    Section IV: ``a = 1.2``, ``b_A = 10``, ``b_P = -5`` on both channels.
    """

    a_right: float = param(1.2, "slope for J >= b_A (eq. (11))")
    a_left: float = param(1.2, "slope for J <= b_P")
    b_right: float = param(10.0, "breakpoint b_A")
    b_left: float = param(-5.0, "breakpoint b_P (<= b_A)")

    def __post_init__(self) -> None:
        for name in ("a_right", "a_left", "b_right", "b_left"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"dead_zone.{name} must be finite")
        if self.a_right <= 0.0 or self.a_left <= 0.0:
            raise ValueError(
                f"dead_zone.a_right and a_left (the slopes) must be > 0, "
                f"got a_right={self.a_right}, a_left={self.a_left}"
            )
        if self.b_left > self.b_right:
            raise ValueError(
                f"dead_zone.b_left = {self.b_left} must be <= dead_zone.b_right = {self.b_right} "
                "(the dead band runs from b_left to b_right: b_P <= b_A in eq. (11))"
            )

    def __call__(self, j: Any, ops: Ops = SCALAR) -> Any:
        """``H(J)``, eq. (11): of one run (floats), or of a batch (``ops`` of arrays, and this
        dead zone's fields holding the runs' values: ``core/batch/stacking.py``).
        """
        left = ops.where(j <= self.b_left, self.a_left * (j - self.b_left), 0.0)
        return ops.where(j >= self.b_right, self.a_right * (j - self.b_right), left)

    def decomposition(self, j: float, a: float | None = None) -> tuple[float, float]:
        """``H(J) = a J + L(J)``, eqs. (12)-(13); returns ``(a, L)``.

        ``a`` defaults to ``a_right`` (the paper's single slope). (14) bounds ``|L|`` by
        :meth:`l_bound` when both slopes are equal.
        """
        slope = self.a_right if a is None else a
        return slope, self(j) - slope * j

    def l_bound(self) -> float:
        """``L*`` of eq. (14): ``max(a b_A, -a b_P)`` (for equal slopes)."""
        return max(self.a_right * abs(self.b_right), self.a_left * abs(self.b_left))
