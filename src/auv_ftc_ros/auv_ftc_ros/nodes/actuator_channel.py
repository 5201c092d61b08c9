"""``actuator_channel`` node: the quantized controller-to-actuator link.

Receives ``mu`` (``/auv/control/mu``) from the nodes in ``security.mu_sources`` only (any other
publisher's samples are dropped and reported: :mod:`auv_msgs_py.pinned`), passes it through the
link model (``link.*``: loss, delay, jitter, bursts, duplication, reordering; core/link.py), runs
the command the link delivers through the core actuator chain (quantizer (15), dead zone (11),
saturation, faults (10)) and publishes the applied ``tau`` (``/auv/actuator/tau``) first, then
the quantizer and dead-zone outputs and the fault and link ground truth. Every chain, fault and
link parameter can be changed live; a change takes effect at the next control sample. In
lock-step the channel still answers every sample at once: a lost or delayed command is the
model's decision, not a wait, so the run equals ``auv-ftc sim`` with the same seed.

Fail-safe: when ``mu`` for the current sample has not arrived within ``failsafe.timeout``
seconds (steady wall clock: in lock-step the simulated clock waits for us) or is non-finite, the
node publishes ``failsafe.tau`` for that sample and a WARN/ERROR on ``/diagnostics``; it stays in
fail-safe, answering each new sample at once, until a valid ``mu`` arrives.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from auv_ftc_ros.builders.node_params import channel_specs
from auv_ftc_ros.builders.scenario import (
    build_chain,
    build_command_path,
    link_spec,
    node_params,
)
from auv_ftc_ros.core.command_path import CommandPath, Delivered
from auv_msgs_py import contract
from auv_msgs_py.cdr import pack_labelled, pack_wrench, unpack_clock, unpack_wrench
from auv_msgs_py.lifecycle import destroyed_on_failure
from auv_msgs_py.node_tools import (
    LEVEL_ERROR,
    LEVEL_OK,
    LEVEL_WARN,
    SourceGuard,
    declare,
    diagnostic,
    diagnostics_publisher,
    publisher,
    run,
    subscription,
    validator,
    values,
)
from auv_msgs_py.timebase import period_ns, seconds, steady_ns

# a mu this many samples ahead of the newest one the channel knows is no sample of the plant's (in
# lock-step a command is at most one ahead: /clock can arrive after it; in real time a controller
# may skip stale samples, never run ahead)
AHEAD_SAMPLES = 10


def _check(vals: dict[str, Any]) -> None:
    table = node_params("actuator_channel", vals)
    build_chain(table)
    link_spec(table)


class ActuatorChannelNode(Node):
    """The actuator channel (see module docstring)."""

    @destroyed_on_failure
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("actuator_channel", **kwargs)
        self.specs = channel_specs()
        vals = declare(self, self.specs)
        table = node_params("actuator_channel", vals)
        self.ts = vals["scenario.control_period"]
        self.ts_ns = period_ns(self.ts, "scenario.control_period")
        # the link modelled even while ideal: a live change can make it lossy
        self.path: CommandPath = build_command_path(table, self.ts, model_ideal_link=True)
        self._apply_node_params(vals)
        self.add_on_set_parameters_callback(validator(self, self.specs, _check))
        self.add_post_set_parameters_callback(self._on_changed)

        self.pub_tau = publisher(self, contract.TAU)
        self.pub_q = publisher(self, contract.QUANTIZED)
        self.pub_dz = publisher(self, contract.DEAD_ZONE)
        self.pub_fault = publisher(self, contract.FAULT_TRUTH)
        self.pub_diag = diagnostics_publisher(self)
        writers = [
            (self.pub_tau, contract.TAU),
            (self.pub_q, contract.QUANTIZED),
            (self.pub_dz, contract.DEAD_ZONE),
            (self.pub_fault, contract.FAULT_TRUTH),
        ]
        self.guard = SourceGuard(self, self.pub_diag, vals["security.resolve_timeout"], writers)
        # reliable (default): DDS retransmits, so only the link model loses commands, reproducibly;
        # best effort: what the network drops is dropped too (docs/interfaces.md)
        reliable = vals["link.qos"] == "reliable"
        mu_topic = replace(contract.MU, qos=replace(contract.MU.qos, reliable=reliable))
        self.mu_pin = self.guard.subscribe(mu_topic, self._on_mu, vals["security.mu_sources"])
        # /clock is not pinned: rclpy's own time source reads it unpinned anyway (docs/security.md)
        subscription(self, contract.CLOCK, self._on_clock)

        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._answered_ns = -1  # newest sample whose tau was published
        self._waiting_ns = -1  # newest sample announced on /clock
        self._waiting_since = 0  # steady ns when it was announced
        self.failsafe = False
        self._last_tau: bytes | None = None
        self.stats = {
            "mu_received": 0,
            "failsafe_samples": 0,
            "nonfinite_mu": 0,
            "late_mu": 0,
            "contract_violations": 0,
        }
        self.create_timer(0.02, self._watchdog, clock=self._steady)
        self.create_timer(1.0, self._report, clock=self._steady)

    # --- parameters -------------------------------------------------------------------
    def _apply_node_params(self, vals: dict[str, Any]) -> None:
        self.timeout_ns = int(vals["failsafe.timeout"] * 1e9)
        self.frame = vals["body_frame"].encode()
        self._vals = vals

    def _on_changed(self, params: list[Any]) -> None:
        vals = values(self, self.specs)
        table = node_params("actuator_channel", vals)
        changed = {p.name for p in params}
        safe = vals["failsafe.tau"]
        # relays and locks kept unless their own parameters changed (CommandPath.retune)
        self.path.retune(build_chain(table), link_spec(table), (safe[0], safe[1]))
        self._apply_node_params(vals)
        if "security.mu_sources" in changed:
            self.mu_pin.set_sources(vals["security.mu_sources"])
        self.get_logger().info(f"parameters changed: {', '.join(sorted(changed))}")

    # --- the link ---------------------------------------------------------------------
    def _on_clock(self, data: bytes) -> None:
        ns = unpack_clock(data)
        # a stamp announced a second time: the plant resent the sample, and tau may be lost.
        # The first /clock of a sample can come after its mu (across containers it does): that
        # is no resend, and answering it again put a duplicate tau on the wire per sample.
        resent = ns == self._waiting_ns
        if resent and ns == self._answered_ns and self._last_tau is not None:
            self.pub_tau.publish(self._last_tau)
            return
        if ns > self._waiting_ns:
            self._waiting_ns = ns
            self._waiting_since = steady_ns()
            if self.failsafe and ns > self._answered_ns:
                self._publish_safe(ns, "controller silent")

    def _on_mu(self, data: bytes) -> None:
        ns, w = unpack_wrench(data)
        self.stats["mu_received"] += 1
        newest = max(self._waiting_ns, self._answered_ns, 0)  # /clock may reach us after mu
        if ns % self.ts_ns or ns > newest + AHEAD_SAMPLES * self.ts_ns:
            self._contract_violation(ns, newest)  # no sample of the plant's: never applied
            return
        if ns <= self._answered_ns:
            self.stats["late_mu"] += 1  # already answered (fail-safe); never apply twice
            return
        mu = (w[0], w[5])
        if not (math.isfinite(mu[0]) and math.isfinite(mu[1])):
            self.stats["nonfinite_mu"] += 1
            self._publish_safe(ns, f"refused: non-finite mu [{mu[0]}, {mu[1]}]", LEVEL_ERROR)
            return
        try:
            out = self.path.apply(self._sample(ns), seconds(ns), mu)
        except ValueError as exc:  # cannot happen for a finite mu; never let it through
            self._publish_safe(ns, f"refused: {exc}", level=LEVEL_ERROR)
            return
        act = out[0]
        self._answered_ns = ns
        self._last_tau = pack_wrench(ns, act.tau, self.frame)
        self.pub_tau.publish(self._last_tau)  # the critical path first
        if self.failsafe:
            self.failsafe = False
            self.pub_diag.publish(
                diagnostic(self, LEVEL_OK, "mu valid again, fail-safe ended", stamp_ns=ns)
            )
        self.pub_q.publish(pack_wrench(ns, act.q, self.frame))
        self.pub_dz.publish(pack_wrench(ns, act.dead_zone, self.frame))
        self._publish_truth(ns, out)

    def _contract_violation(self, ns: int, newest: int) -> None:
        """A ``mu`` whose stamp is no sample the plant announced (a wall-clock stamp, a time
        off the control grid): said once, loudly, so the launcher stops the run at once.
        """
        self.stats["contract_violations"] += 1
        if self.stats["contract_violations"] > 1:
            return
        what = (
            f"contract violation on {self.mu_pin.resolved}: mu stamped {ns} ns "
            f"(t={seconds(ns):.6f} s), but the newest sample is {newest} ns; "
            "a controller answers each odometry stamp with a mu of the same stamp "
            "(docs/interfaces.md)"
        )
        self.get_logger().error(what)
        self.pub_diag.publish(diagnostic(self, LEVEL_ERROR, what, {"stamp_ns": ns}))

    def _sample(self, ns: int) -> int:
        """The control sample of stamp ``ns`` (the link model counts in samples)."""
        return round(ns / self.ts_ns)

    def _publish_truth(self, ns: int, out: Delivered) -> None:
        truth = self.path.truth_row(seconds(ns), out)
        self.pub_fault.publish(pack_labelled(contract.FAULT_TRUTH_LABEL, truth))

    def _publish_safe(self, ns: int, why: str, level: bytes = LEVEL_WARN) -> None:
        """Fail safe for sample ``ns``: publish ``failsafe.tau`` and say why."""
        self._answered_ns = max(self._answered_ns, ns)
        self.stats["failsafe_samples"] += 1
        out = self.path.fail_safe(self._sample(ns))
        self._last_tau = pack_wrench(ns, out[0].tau, self.frame)
        self.pub_tau.publish(self._last_tau)
        self._publish_truth(ns, out)
        if not self.failsafe or level == LEVEL_ERROR:
            self.get_logger().warning(f"fail-safe at t={seconds(ns):.3f} s: {why}")
            tau = self.path.failsafe_tau
            self.pub_diag.publish(
                diagnostic(self, level, f"fail-safe: {why}", {"t": seconds(ns), "tau": tau}, ns)
            )
        self.failsafe = True

    def _watchdog(self) -> None:
        if self._waiting_ns > self._answered_ns and not self.failsafe:
            if steady_ns() - self._waiting_since > self.timeout_ns:
                self._publish_safe(
                    self._waiting_ns, f"mu stale for more than {self.timeout_ns / 1e9:g} s"
                )

    def _report(self) -> None:
        level = LEVEL_WARN if self.failsafe else LEVEL_OK
        msg = "fail-safe" if self.failsafe else "ok"
        link = {f"link_{k}": v for k, v in self.path.link.stats._asdict().items()}
        entries = {
            **self.stats,
            **link,
            "foreign_commands": self.mu_pin.dropped,
            **self.guard.stats(),
        }
        self.pub_diag.publish(diagnostic(self, level, msg, entries, max(self._answered_ns, 0)))


def main(args: list[str] | None = None) -> int:
    """``ros2 run auv_ftc_ros actuator_channel``."""
    return run(ActuatorChannelNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
