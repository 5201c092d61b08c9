"""The actuator channel between controller and plant, per channel e in {u, r}:

``mu_e`` -> quantizer ``J_e = Q(mu_e)`` (15) -> dead zone ``tau_f_e = H(J_e)`` (11) ->
saturation ``|tau_f_e| <= tau_max_e`` -> fault ``tau_e = gamma_e tau_f_e + chi_e`` (10) -> plant.

The saturation is not in the paper (its default is unbounded); it models the thruster's limit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

from auv_ftc_ros.core.dead_zone import DeadZone
from auv_ftc_ros.core.faults import HEALTHY, ChannelFault, FaultSpec, FaultState
from auv_ftc_ros.core.quantizer import Quantizer, make_quantizer
from auv_ftc_ros.core.saturation import saturate
from auv_msgs_py.contract import CHANNELS


class ActuatorOutput(NamedTuple):
    """Every signal of the chain at one control sample (``(u, r)`` pairs)."""

    q: tuple[float, float]  # quantizer output J = Q(mu)
    dead_zone: tuple[float, float]  # tau_f = H(J), after saturation
    tau: tuple[float, float]  # applied to the plant
    faults: tuple[FaultState, FaultState]


def failsafe_output(tau: tuple[float, float]) -> ActuatorOutput:
    """What the channel applies when it fails safe (no valid command): ``failsafe.tau`` as it
    is, past quantizer, dead zone and faults, whose states stay untouched (the node graph's
    stale-command fail-safe and the link model's ``failsafe`` policy alike).
    """
    return ActuatorOutput((0.0, 0.0), (0.0, 0.0), tau, (HEALTHY, HEALTHY))


@dataclass
class ActuatorChannel:
    """One channel: quantizer, dead zone, saturation, fault."""

    quantizer: Quantizer
    dead_zone: DeadZone = field(default_factory=DeadZone)
    tau_max: float = math.inf
    fault: ChannelFault = field(default_factory=ChannelFault)

    def __post_init__(self) -> None:
        if not (self.tau_max > 0.0):
            raise ValueError(f"saturation (tau_max) must be > 0, got {self.tau_max!r}")

    def reset(self) -> None:
        """Reset the quantizer's relay and any lock."""
        self.quantizer.reset()
        self.fault.reset()

    def apply(self, t: float, mu: float) -> tuple[float, float, float, FaultState]:
        """One sample: returns ``(J, tau_f, tau, fault truth)``."""
        j = self.quantizer.quantize(mu)
        tau_f = saturate(self.dead_zone(j), self.tau_max)
        tau, st = self.fault.apply(t, tau_f)
        return j, tau_f, tau, st


class ActuatorChain:
    """Both channels ``(u, r)``; refuses a non-finite ``mu`` so none reaches the plant."""

    def __init__(self, channels: tuple[ActuatorChannel, ActuatorChannel]) -> None:
        self.channels = channels

    @classmethod
    def paper(cls) -> ActuatorChain:
        """Section IV chain: hysteresis quantizer (u_min 5, delta 0.2, 50 levels), dead zone
        (a 1.2, b_A 10, b_P -5), no saturation, healthy actuators.
        """
        u, r = (ActuatorChannel(make_quantizer("hysteresis")) for _ in CHANNELS)
        return cls((u, r))

    def reset(self) -> None:
        """Reset both channels."""
        for ch in self.channels:
            ch.reset()

    def set_fault(self, channel: str, spec: FaultSpec) -> None:
        """Replace one channel's fault description (``'u'`` or ``'r'``)."""
        self.channels[CHANNELS.index(channel)].fault.set_spec(spec)

    @property
    def switches(self) -> dict[str, int]:
        """Quantizer output switches per channel since reset."""
        return {n: ch.quantizer.switches for n, ch in zip(CHANNELS, self.channels, strict=True)}

    def apply(self, t: float, mu: Sequence[float]) -> ActuatorOutput:
        """Run one control sample through the chain.

        Raises:
            ValueError: if ``mu`` has a non-finite entry (callers fail safe on it).

        """
        mu_u, mu_r = float(mu[0]), float(mu[1])
        if not (math.isfinite(mu_u) and math.isfinite(mu_r)):
            raise ValueError(f"non-finite mu refused by the actuator channel: [{mu_u}, {mu_r}]")
        ju, fu, tu, su = self.channels[0].apply(t, mu_u)
        jr, fr, tr, sr = self.channels[1].apply(t, mu_r)
        return ActuatorOutput((ju, jr), (fu, fr), (tu, tr), (su, sr))
