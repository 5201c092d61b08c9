"""``actuator_channel`` node: the quantized controller-to-actuator link.

Receives ``mu`` (``/auv/control/mu``), runs it through the core actuator chain (quantizer (15),
dead zone (11), saturation, faults (10)) and publishes the applied ``tau`` (``/auv/actuator/tau``)
first, then the quantizer and dead-zone outputs and the fault ground truth. Every chain and
fault parameter can be changed live; a change takes effect at the next control sample.

Fail-safe: when ``mu`` for the current sample has not arrived within ``failsafe.timeout``
seconds (steady wall clock: in lock-step the simulated clock waits for us) or is non-finite, the
node publishes ``failsafe.tau`` for that sample and a WARN/ERROR on ``/diagnostics``; it stays in
fail-safe, answering each new sample at once, until a valid ``mu`` arrives.
"""

from __future__ import annotations

import math
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from auv_ftc_ros.core.actuator_chain import CHANNELS, ActuatorChain
from auv_ftc_ros.core.faults import FaultSpec
from auv_ftc_ros.core.quantizer import QUANTIZER_TYPES
from auv_ftc_ros.scenario import Params, build_chain, fault_spec
from auv_msgs_py import contract as c
from auv_msgs_py.cdr import pack_labelled, pack_wrench, unpack_clock, unpack_wrench
from auv_msgs_py.node_tools import (
    LEVEL_ERROR,
    LEVEL_OK,
    LEVEL_WARN,
    SCENARIO_SPECS,
    ParamSpec,
    declare,
    diagnostic,
    diagnostics_publisher,
    run,
    specs_from_dataclass,
    validator,
    values,
)
from auv_msgs_py.timebase import seconds

_FAULT_DESCRIPTIONS = {
    "enabled": "fault on/off",
    "loe": "loss of effectiveness gamma in (0, 1] (eq. (10)); 1 = healthy",
    "bias": "bias chi (N or N m) (eq. (10))",
    "lock": "lock-in-place (Remark 2)",
    "lock_hold": "lock at the value of engagement (true) or at lock_value (false)",
    "lock_value": "locked actuator output (N or N m)",
    "start": "activation time (s, simulated); a time in the past acts at the next sample",
    "profile": "step | ramp | intermittent",
    "ramp_duration": "ramp length (s)",
    "period": "intermittent period (s)",
    "duty": "intermittent duty cycle in (0, 1]",
}
_FAULT_RANGES = {"loe": (0.0, 1.0), "duty": (0.0, 1.0)}


def channel_specs() -> list[ParamSpec]:
    """Every parameter of the actuator channel."""
    specs = list(SCENARIO_SPECS)
    specs += [
        ParamSpec("quantizer.type", "hysteresis", f"one of {', '.join(QUANTIZER_TYPES)}"),
        ParamSpec("quantizer.u_min", [5.0, 5.0], "smallest level u_min per channel (N, N m)"),
        ParamSpec("quantizer.delta", [0.2, 0.2], "delta in (0, 1) per channel; rho = (1-d)/(1+d)"),
        ParamSpec("quantizer.levels", 50, "number of levels i", lo=1, hi=1000),
        ParamSpec("quantizer.step", [5.0, 5.0], "uniform quantizer step per channel"),
        ParamSpec("dead_zone.a_right", [1.2, 1.2], "slope for J >= b_A (eq. (11))"),
        ParamSpec("dead_zone.a_left", [1.2, 1.2], "slope for J <= b_P"),
        ParamSpec("dead_zone.b_right", [10.0, 10.0], "breakpoint b_A"),
        ParamSpec("dead_zone.b_left", [-5.0, -5.0], "breakpoint b_P (<= b_A)"),
        ParamSpec("saturation", [0.0, 0.0], "|tau_f| limit per channel; 0 = none"),
        ParamSpec("failsafe.timeout", 0.5, "stale-mu timeout (s, steady clock)", lo=0.001, hi=60.0),
        ParamSpec("failsafe.tau", [0.0, 0.0], "tau applied when mu is stale or non-finite"),
        ParamSpec("body_frame", c.DEFAULT_BODY_FRAME, "frame id of the wrenches", read_only=True),
    ]
    for ch in CHANNELS:
        specs += specs_from_dataclass(
            FaultSpec(), f"fault.{ch}.", _FAULT_DESCRIPTIONS, _FAULT_RANGES
        )
    return specs


def _check(vals: dict[str, Any]) -> None:
    build_chain(Params("actuator_channel", vals))
    timeout, safe = vals["failsafe.timeout"], vals["failsafe.tau"]
    if len(safe) != 2 or not all(math.isfinite(v) for v in safe):
        raise ValueError("failsafe.tau must be two finite numbers")
    if not timeout > 0.0:
        raise ValueError("failsafe.timeout must be > 0")


class ActuatorChannelNode(Node):
    """The actuator channel (see module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("actuator_channel", **kwargs)
        self.specs = channel_specs()
        vals = declare(self, self.specs)
        _check(vals)
        self.chain: ActuatorChain = build_chain(Params("actuator_channel", vals))
        self._apply_node_params(vals)
        self.add_on_set_parameters_callback(validator(self, self.specs, _check))
        self.add_post_set_parameters_callback(self._on_changed)

        self.pub_tau = self.create_publisher(c.TAU.msg_type, c.TAU.name, c.TAU.qos)
        self.pub_q = self.create_publisher(c.QUANTIZED.msg_type, c.QUANTIZED.name, c.QUANTIZED.qos)
        self.pub_dz = self.create_publisher(c.DEAD_ZONE.msg_type, c.DEAD_ZONE.name, c.DEAD_ZONE.qos)
        self.pub_fault = self.create_publisher(
            c.FAULT_TRUTH.msg_type, c.FAULT_TRUTH.name, c.FAULT_TRUTH.qos
        )
        self.pub_diag = diagnostics_publisher(self)
        self.create_subscription(c.MU.msg_type, c.MU.name, self._on_mu, c.MU.qos, raw=True)
        self.create_subscription(
            c.CLOCK.msg_type, c.CLOCK.name, self._on_clock, c.CLOCK.qos, raw=True
        )

        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._answered_ns = -1  # newest sample whose tau was published
        self._waiting_ns = -1  # newest sample announced on /clock
        self._waiting_since = 0  # steady ns when it was announced
        self.failsafe = False
        self._last_tau: bytes | None = None
        self.stats = {"mu_received": 0, "failsafe_samples": 0, "nonfinite_mu": 0, "late_mu": 0}
        self.create_timer(0.02, self._watchdog, clock=self._steady)
        self.create_timer(1.0, self._report, clock=self._steady)

    # --- parameters -------------------------------------------------------------------
    def _apply_node_params(self, vals: dict[str, Any]) -> None:
        self.timeout_ns = int(vals["failsafe.timeout"] * 1e9)
        self.safe_tau = (float(vals["failsafe.tau"][0]), float(vals["failsafe.tau"][1]))
        self.frame = vals["body_frame"].encode()
        self._vals = vals

    def _on_changed(self, params: list[Any]) -> None:
        vals = values(self, self.specs)
        new = build_chain(Params("actuator_channel", vals))
        changed = {p.name for p in params}
        for i, ch in enumerate(CHANNELS):
            old = self.chain.channels[i]
            if not any(n.startswith("quantizer.") for n in changed):
                new.channels[i].quantizer = old.quantizer  # keep the relay's state
            old.fault.set_spec(fault_spec(Params("actuator_channel", vals), ch))
            new.channels[i].fault = old.fault  # keep a lock's captured value
        self.chain = new
        self._apply_node_params(vals)
        self.get_logger().info(f"parameters changed: {', '.join(sorted(changed))}")

    # --- the link ---------------------------------------------------------------------
    def _on_clock(self, data: bytes) -> None:
        ns = unpack_clock(data)
        if ns == self._answered_ns and self._last_tau is not None:
            self.pub_tau.publish(self._last_tau)  # the plant resent the sample: tau may be lost
            return
        if ns > self._waiting_ns:
            self._waiting_ns = ns
            self._waiting_since = self._steady.now().nanoseconds
            if self.failsafe and ns > self._answered_ns:
                self._publish_safe(ns, "controller silent")

    def _on_mu(self, data: bytes) -> None:
        ns, w = unpack_wrench(data)
        self.stats["mu_received"] += 1
        if ns <= self._answered_ns:
            self.stats["late_mu"] += 1  # already answered (fail-safe); never apply twice
            return
        mu = (w[0], w[5])
        try:
            out = self.chain.apply(seconds(ns), mu)
        except ValueError as exc:  # non-finite mu
            self.stats["nonfinite_mu"] += 1
            self._publish_safe(ns, f"refused: {exc}", level=LEVEL_ERROR)
            return
        self._answered_ns = ns
        self._last_tau = pack_wrench(ns, out.tau, self.frame)
        self.pub_tau.publish(self._last_tau)  # the critical path first
        if self.failsafe:
            self.failsafe = False
            self.pub_diag.publish(
                diagnostic(self, LEVEL_OK, "mu valid again, fail-safe ended", stamp_ns=ns)
            )
        self.pub_q.publish(pack_wrench(ns, out.q, self.frame))
        self.pub_dz.publish(pack_wrench(ns, out.dead_zone, self.frame))
        fu, fr = out.faults
        self.pub_fault.publish(
            pack_labelled(
                c.FAULT_LABEL,
                (
                    seconds(ns),
                    fu.gamma,
                    fr.gamma,
                    fu.chi,
                    fr.chi,
                    float(fu.locked),
                    float(fr.locked),
                    0.0,
                ),
            )
        )

    def _publish_safe(self, ns: int, why: str, level: bytes = LEVEL_WARN) -> None:
        """Fail safe for sample ``ns``: publish ``failsafe.tau`` and say why."""
        self._answered_ns = max(self._answered_ns, ns)
        self.stats["failsafe_samples"] += 1
        self._last_tau = pack_wrench(ns, self.safe_tau, self.frame)
        self.pub_tau.publish(self._last_tau)
        self.pub_fault.publish(
            pack_labelled(c.FAULT_LABEL, (seconds(ns), 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0))
        )
        if not self.failsafe or level == LEVEL_ERROR:
            self.get_logger().warning(f"fail-safe at t={seconds(ns):.3f} s: {why}")
            self.pub_diag.publish(
                diagnostic(
                    self, level, f"fail-safe: {why}", {"t": seconds(ns), "tau": self.safe_tau}, ns
                )
            )
        self.failsafe = True

    def _watchdog(self) -> None:
        if self._waiting_ns > self._answered_ns and not self.failsafe:
            if self._steady.now().nanoseconds - self._waiting_since > self.timeout_ns:
                self._publish_safe(
                    self._waiting_ns, f"mu stale for more than {self.timeout_ns / 1e9:g} s"
                )

    def _report(self) -> None:
        level = LEVEL_WARN if self.failsafe else LEVEL_OK
        msg = "fail-safe" if self.failsafe else "ok"
        self.pub_diag.publish(
            diagnostic(self, level, msg, dict(self.stats), max(self._answered_ns, 0))
        )


def main(args: list[str] | None = None) -> int:
    """``ros2 run auv_ftc_ros actuator_channel``."""
    return run(ActuatorChannelNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
