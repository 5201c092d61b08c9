"""The actuator chain between the command link and the plant, per axis e in {u, r}:

``mu_e`` -> quantizer ``J_e = Q(mu_e)`` (15) -> dead zone ``tau_f_e = H(J_e)`` (11) ->
saturation ``|tau_f_e| <= tau_max_e`` -> fault ``tau_e = gamma_e tau_f_e + chi_e`` (10) -> plant.

The saturation is not in the paper (its default is unbounded); it models the thruster's limit.
The chain is one half of a sample's command path (:mod:`auv_ftc_ros.core.command_path`, the link
and the fail-safe around it); "actuator channel" names that whole path and the node running it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import NamedTuple

from auv_ftc_ros.core.dead_zone import DeadZone
from auv_ftc_ros.core.faults import ChannelFault, FaultSpec, FaultState
from auv_ftc_ros.core.quantizer import Quantizer, make_quantizer
from auv_ftc_ros.core.saturation import saturate
from auv_msgs_py.contract import CHANNELS


class ActuatorOutput(NamedTuple):
    """Every signal of the chain at one control sample (``(u, r)`` pairs)."""

    q: tuple[float, float]  # quantizer output J = Q(mu)
    dead_zone: tuple[float, float]  # tau_f = H(J), after saturation
    tau: tuple[float, float]  # applied to the plant
    faults: tuple[FaultState, FaultState]


@dataclass
class ActuatorAxis:
    """One axis of the chain (``u`` or ``r``): quantizer, dead zone, saturation, fault."""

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
    """Both axes ``(u, r)``; refuses a non-finite ``mu`` so none reaches the plant."""

    def __init__(self, axes: tuple[ActuatorAxis, ActuatorAxis]) -> None:
        self.axes = axes

    @classmethod
    def paper(cls) -> ActuatorChain:
        """Section IV chain: hysteresis quantizer (u_min 5, delta 0.2, 50 levels), dead zone
        (a 1.2, b_A 10, b_P -5), no saturation, healthy actuators.
        """
        u, r = (ActuatorAxis(make_quantizer("hysteresis")) for _ in CHANNELS)
        return cls((u, r))

    def reset(self) -> None:
        """Reset both axes."""
        for axis in self.axes:
            axis.reset()

    def set_fault(self, channel: str, spec: FaultSpec) -> None:
        """Replace one axis' fault description (``'u'`` or ``'r'``)."""
        self.axes[CHANNELS.index(channel)].fault.set_spec(spec)

    def retune(self, new: ActuatorChain) -> None:
        """Take ``new``'s parameters mid-run (a live parameter change).

        Each relay keeps its state unless its quantizer's own parameters changed (then it starts
        from ``new``'s, at rest); each fault keeps its lock's captured value
        (:meth:`ChannelFault.set_spec` releases it when the lock is switched off); the dead zone
        and the saturation are ``new``'s.
        """
        for axis, fresh in zip(self.axes, new.axes, strict=True):
            if not same_parameters(axis.quantizer, fresh.quantizer):
                axis.quantizer = fresh.quantizer
            axis.dead_zone = fresh.dead_zone
            axis.tau_max = fresh.tau_max
            axis.fault.set_spec(fresh.fault.spec)

    @property
    def switches(self) -> dict[str, int]:
        """Quantizer output switches per axis since reset."""
        return {n: a.quantizer.switches for n, a in zip(CHANNELS, self.axes, strict=True)}

    def apply(self, t: float, mu: Sequence[float]) -> ActuatorOutput:
        """Run one control sample through the chain.

        Raises:
            ValueError: if ``mu`` has a non-finite entry (callers fail safe on it).

        """
        mu_u, mu_r = float(mu[0]), float(mu[1])
        if not (math.isfinite(mu_u) and math.isfinite(mu_r)):
            raise ValueError(f"non-finite mu refused by the actuator channel: [{mu_u}, {mu_r}]")
        ju, fu, tu, su = self.axes[0].apply(t, mu_u)
        jr, fr, tr, sr = self.axes[1].apply(t, mu_r)
        return ActuatorOutput((ju, jr), (fu, fr), (tu, tr), (su, sr))


def same_parameters(a: object, b: object) -> bool:
    """Whether two quantizers are of one kind with equal parameters (their dataclass fields made
    at construction; the relay's state and counts are not parameters).
    """
    if type(a) is not type(b):
        return False
    names = [f.name for f in fields(a) if f.init]  # type: ignore[arg-type]
    return all(getattr(a, n) == getattr(b, n) for n in names)
