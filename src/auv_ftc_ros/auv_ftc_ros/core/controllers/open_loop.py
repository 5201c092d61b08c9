"""Open-loop controller: constant ``mu = [tau_u, tau_r]`` (manoeuvring tests, plant checks),
written once against :class:`auv_ftc_ros.core.ops.Ops` like any plug-in.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from auv_ftc_ros.core.controllers.base import ControlOutput
from auv_ftc_ros.core.controllers.plugin import ControllerContext, gain
from auv_ftc_ros.core.ops import SCALAR, Ops


@dataclass(frozen=True)
class OpenLoopGains:
    """The constant command (the parameters ``open_loop.tau_u``, ``open_loop.tau_r``)."""

    tau_u: float = gain(0.0, "open-loop surge force", unit="N")
    tau_r: float = gain(0.0, "open-loop yaw moment", unit="N m")


class OpenLoopLaw:
    """Applies a constant command; the state and the reference are ignored."""

    def __init__(
        self, gains: OpenLoopGains, context: ControllerContext | None = None, ops: Ops = SCALAR
    ) -> None:
        self.gains = gains

    def reset(self) -> None:
        """Stateless."""

    def retune(self, gains: OpenLoopGains) -> None:
        """Apply the new constant command from now on."""
        self.gains = gains

    def compute(self, t: float, state: Sequence[Any], ref: Any) -> ControlOutput:
        """``mu = [tau_u, tau_r]``."""
        return ControlOutput((self.gains.tau_u, self.gains.tau_r), {})
