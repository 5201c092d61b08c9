"""Actuator faults, eq. (10): ``tau = gamma tau_f + chi``, plus lock-in-place (Remark 2).

One :class:`ChannelFault` per channel. A fault is described by its severity (``loe`` = gamma,
``bias`` = chi, optional lock) and its activation profile (``step`` at ``start``, linear ``ramp``
over ``ramp_duration``, or ``intermittent`` with ``period`` and ``duty``). "Set directly" is a
step with ``start`` at or before now. The activation ``a(t)`` in [0, 1] blends from healthy to
faulty: ``gamma(t) = 1 - a (1 - loe)``, ``chi(t) = a bias``. Lock-in-place holds the actuator
output ``tau_f`` at ``lock_value`` (or, with ``lock_hold``, at its value when the lock engaged)
while ``a(t) = 1``; loss of effectiveness and bias still act on the locked value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

FAULT_PROFILES = ("step", "ramp", "intermittent")


@dataclass(frozen=True)
class FaultSpec:
    """Severity and activation of one channel's fault (defaults: healthy)."""

    enabled: bool = False
    loe: float = 1.0  # gamma, effectiveness in (0, 1]
    bias: float = 0.0  # chi, N or N m
    lock: bool = False
    lock_hold: bool = True  # lock at the value of engagement, else at lock_value
    lock_value: float = 0.0
    start: float = 0.0
    profile: str = "step"
    ramp_duration: float = 1.0
    period: float = 10.0
    duty: float = 0.5

    def __post_init__(self) -> None:
        if not (0.0 < self.loe <= 1.0):
            raise ValueError(f"loe (gamma of eq. (10)) must lie in (0, 1], got {self.loe!r}")
        if not math.isfinite(self.bias):
            raise ValueError(f"bias must be finite, got {self.bias!r}")
        if not math.isfinite(self.start):
            raise ValueError(f"start must be finite, got {self.start!r}")
        if self.profile not in FAULT_PROFILES:
            raise ValueError(f"profile must be one of {FAULT_PROFILES}, got {self.profile!r}")
        if not (self.ramp_duration > 0.0 and math.isfinite(self.ramp_duration)):
            raise ValueError(f"ramp_duration must be > 0, got {self.ramp_duration!r}")
        if not (self.period > 0.0 and math.isfinite(self.period)):
            raise ValueError(f"period must be > 0, got {self.period!r}")
        if not (0.0 < self.duty <= 1.0):
            raise ValueError(f"duty must lie in (0, 1], got {self.duty!r}")
        if not math.isfinite(self.lock_value):
            raise ValueError(f"lock_value must be finite, got {self.lock_value!r}")

    def activation(self, t: float) -> float:
        """``a(t)`` in [0, 1]."""
        if not self.enabled or t < self.start:
            return 0.0
        since = t - self.start
        if self.profile == "ramp":
            return min(1.0, since / self.ramp_duration)
        if self.profile == "intermittent":
            return 1.0 if (since % self.period) < self.duty * self.period else 0.0
        return 1.0


class FaultState(NamedTuple):
    """Ground truth of one channel at one instant."""

    gamma: float
    chi: float
    locked: bool
    activation: float


HEALTHY = FaultState(gamma=1.0, chi=0.0, locked=False, activation=0.0)


@dataclass
class ChannelFault:
    """Applies eq. (10) and lock-in-place to one channel; holds the lock's captured value."""

    spec: FaultSpec = field(default_factory=FaultSpec)
    _held: float | None = field(default=None, init=False)
    _last: FaultState = field(default=HEALTHY, init=False)  # the last state (mostly constant)

    def reset(self) -> None:
        """Release any lock."""
        self._held = None

    def set_spec(self, spec: FaultSpec) -> None:
        """Replace the fault description; takes effect at the next :meth:`apply`."""
        if not (spec.lock and spec.enabled):
            self._held = None
        self.spec = spec
        self._last = HEALTHY

    def state(self, t: float) -> FaultState:
        """Ground truth at time ``t``."""
        a = self.spec.activation(t)
        if a == self._last.activation:  # a step stays at a = 1: no new object per sample
            return self._last
        self._last = FaultState(
            gamma=1.0 - a * (1.0 - self.spec.loe),
            chi=a * self.spec.bias,
            locked=self.spec.lock and a >= 1.0,
            activation=a,
        )
        return self._last

    def apply(self, t: float, tau_f: float) -> tuple[float, FaultState]:
        """``tau = gamma (locked or live tau_f) + chi``, eq. (10); returns ``(tau, truth)``."""
        if not self.spec.enabled or t < self.spec.start:
            self._held = None
            return tau_f, HEALTHY
        st = self.state(t)
        if st.locked:
            if self._held is None:
                self._held = tau_f if self.spec.lock_hold else self.spec.lock_value
            tau_f = self._held
        else:
            self._held = None
        return st.gamma * tau_f + st.chi, st
