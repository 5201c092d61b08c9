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

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from auv_ftc_ros.core.ops import SCALAR, Ops
from auv_msgs_py.params import check_fields, param


def _step(ops: Ops, f: FaultSpec, since: Any) -> Any:
    """Fully active from ``start`` on."""
    return 1.0


def _ramp(ops: Ops, f: FaultSpec, since: Any) -> Any:
    """From healthy to fully active in ``ramp_duration``."""
    return ops.minimum(1.0, since / f.ramp_duration)


def _intermittent(ops: Ops, f: FaultSpec, since: Any) -> Any:
    """Fully active for the first ``duty`` of each ``period``, healthy for the rest."""
    return ops.where(since % f.period < f.duty * f.period, 1.0, 0.0)


# a(t) of each profile, ``since`` = t - start >= 0 (one run calls its profile's; a batch each
# profile its runs have)
ACTIVATION_PROFILES: dict[str, Callable[[Ops, FaultSpec, Any], Any]] = {
    "step": _step,
    "ramp": _ramp,
    "intermittent": _intermittent,
}


FAULT_PROFILES = tuple(ACTIVATION_PROFILES)


@dataclass(frozen=True)
class FaultSpec:
    """Severity and activation of one channel's fault (defaults: healthy)."""

    enabled: bool = param(False, "fault on/off")
    loe: float = param(
        1.0, "loss of effectiveness gamma in (0, 1] (eq. (10)); 1 = healthy", lo=0.0, hi=1.0
    )
    bias: float = param(0.0, "bias chi (eq. (10))", unit="N or N m")
    lock: bool = param(False, "lock-in-place (Remark 2)")
    lock_hold: bool = param(True, "lock at the value of engagement (true) or at lock_value (false)")
    lock_value: float = param(0.0, "locked actuator output", unit="N or N m")
    start: float = param(
        0.0, "activation time (s, simulated); a time in the past acts at the next sample"
    )
    profile: str = param("step", " | ".join(FAULT_PROFILES), choices=FAULT_PROFILES)
    ramp_duration: float = param(1.0, "ramp length", unit="s")
    period: float = param(10.0, "intermittent period", unit="s")
    duty: float = param(0.5, "intermittent duty cycle in (0, 1]", lo=0.0, hi=1.0)

    def __post_init__(self) -> None:
        # the open ends first (the fields state the closed ranges), then what the fields state:
        # finite numbers, the ranges, the profile's name
        for name, what in (
            ("loe", "(gamma of eq. (10)) must lie in (0, 1]"),
            ("duty", "must lie in (0, 1]"),
            ("ramp_duration", "must be > 0"),
            ("period", "must be > 0"),
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} {what}, got {getattr(self, name)!r}")
        check_fields(self, "")


def fault_activation(ops: Ops, f: FaultSpec, t: float) -> Any:
    """``a(t)`` of the fault ``f`` (a :class:`FaultSpec`, or one whose fields hold arrays over
    the runs of a batch, profiles included): 0 before ``start``, then its profile's.
    """
    since = t - f.start
    a: Any = 0.0
    for name, profile in ACTIVATION_PROFILES.items():
        chosen = f.profile == name
        if ops.any(chosen):
            a = ops.where(chosen, profile(ops, f, since), a)
    return ops.where(f.enabled & (t >= f.start), a, 0.0)


def fault_gains(f: FaultSpec, a: Any) -> tuple[Any, Any, Any]:
    """Eq. (10)'s ``(gamma, chi)`` at activation ``a``, blended from healthy (``a = 0``) to the
    fault's ``(loe, bias)`` (``a = 1``), and whether a lock holds (fully active, ``lock`` set).
    """
    return 1.0 - a * (1.0 - f.loe), a * f.bias, f.lock & (a >= 1.0)


def fault_lock(
    ops: Ops, f: FaultSpec, locked: Any, tau_f: Any, held: Any, has_held: Any, active: Any = True
) -> tuple[Any, Any, Any]:
    """Lock-in-place: the actuator output the fault acts on (the held value while ``locked``,
    else the live ``tau_f``), and the new ``(held, has_held)``: a lock captures ``tau_f`` (or
    ``lock_value``) when it engages; only ``active`` runs capture (a batch's ended runs keep
    their state).

    Returns:
        ``(live, held, has_held)``.

    """
    capture = ops.where(has_held, False, locked & active)
    held = ops.where(capture, ops.where(f.lock_hold, tau_f, f.lock_value), held)
    has_held = ops.where(active, locked, has_held)
    return ops.where(locked, held, tau_f), held, has_held


def fault_law(
    ops: Ops, f: FaultSpec, t: float, tau_f: Any, held: Any, has_held: Any, active: Any = True
) -> tuple[Any, Any, Any, Any, Any, Any]:
    """Eq. (10) with lock-in-place, one sample, every part of it: ``tau = gamma (locked or live
    tau_f) + chi``, in a batch (arrays, ``f`` a :class:`FaultSpec` whose fields hold the runs'
    values). One run (:class:`ChannelFault`) calls the same parts, each only when its answer
    can have changed.

    Returns:
        ``(tau, gamma, chi, locked, held, has_held)``.

    """
    a = fault_activation(ops, f, t)
    on = f.enabled & (t >= f.start)
    gamma, chi, locked = fault_gains(f, a)
    live, held, has_held = fault_lock(ops, f, locked, tau_f, held, has_held, active)
    tau = ops.where(on, gamma * live + chi, tau_f)
    return tau, ops.where(on, gamma, 1.0), ops.where(on, chi, 0.0), locked, held, has_held


class FaultState(NamedTuple):
    """Ground truth of one channel at one instant."""

    gamma: float
    chi: float
    locked: bool
    activation: float


HEALTHY = FaultState(gamma=1.0, chi=0.0, locked=False, activation=0.0)


@dataclass
class ChannelFault:
    """Applies eq. (10) and lock-in-place to one channel (:func:`fault_law`); holds the lock's
    captured value.
    """

    spec: FaultSpec = field(default_factory=FaultSpec)
    _held: float = field(default=0.0, init=False)
    _has_held: bool = field(default=False, init=False)
    _last: FaultState = field(default=HEALTHY, init=False)  # the last state (mostly constant)

    def reset(self) -> None:
        """Release any lock."""
        self._has_held = False

    def set_spec(self, spec: FaultSpec) -> None:
        """Replace the fault description; takes effect at the next :meth:`apply`."""
        if not (spec.lock and spec.enabled):
            self._has_held = False
        self.spec = spec
        self._last = HEALTHY

    def apply(self, t: float, tau_f: float) -> tuple[float, FaultState]:
        """``tau = gamma (locked or live tau_f) + chi``, eq. (10); returns ``(tau, truth)``.

        The parts of :func:`fault_law`, each when its answer can change: none while healthy,
        the gains when the activation moves (a step's stays at 1), the lock while it holds.
        """
        spec = self.spec
        if not spec.enabled or t < spec.start:
            self._has_held = False
            return tau_f, HEALTHY
        a = ACTIVATION_PROFILES[spec.profile](SCALAR, spec, t - spec.start)  # on: its profile's
        st = self._last
        if a != st.activation:
            st = self._last = FaultState(*fault_gains(spec, a), a)
        if st.locked or self._has_held:
            tau_f, self._held, self._has_held = fault_lock(
                SCALAR, spec, st.locked, tau_f, self._held, self._has_held
            )
        return st.gamma * tau_f + st.chi, st
