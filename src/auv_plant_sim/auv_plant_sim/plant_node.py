"""``plant`` node: the AUV simulator, the clock of the graph.

Publishes ``/clock``, ``/auv/odometry`` and the disturbance ground truth; applies
``/auv/actuator/tau``. With a vehicle of actuators (parameter ``vehicle``, docs/vehicles.md) it
allocates ``tau`` to them, publishes their set-points, states and outputs
(``/auv/vehicle/actuators``) and takes each one's fault live (``actuator.NAME.fault.*``, from
the next integration step). With a navigation error (``navigation.*``, docs/navigation.md),
``/auv/odometry`` carries the navigation's solution, what the controller reads, and the truth
goes to ``/auv/truth/odometry``; the model sits in this node, not in one of its own: a node
would add a hop to every lock-step sample (docs/navigation.md, "In the graph"). Two modes
(parameter ``mode``):

- ``lockstep``: the plant advances one control period only when it holds the ``tau`` stamped with
  the current sample, so a run is deterministic and as fast as the graph allows.
- ``realtime``: a steady wall-clock timer advances one period every ``Ts``, holding the latest
  ``tau`` (zero-order hold). The loop latency (odometry published -> its ``tau`` received) and the
  deadline misses (no ``tau`` for the previous sample at a tick) are measured and published on
  ``/diagnostics``.

The run starts on the ``/plant/start`` service (``std_srvs/Trigger``), or by itself with
``autostart`` once the controller and the actuator channel are connected.
"""

from __future__ import annotations

import statistics
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_srvs.srv import Trigger

from auv_msgs_py import contract
from auv_msgs_py.cdr import pack_clock, pack_labelled, pack_odometry, pack_wrench, unpack_wrench
from auv_msgs_py.errors import SimulationDiverged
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
    unmatched_readers,
    validator,
    values,
)
from auv_msgs_py.params import Params, check_timing, spec_table
from auv_msgs_py.state import measured_state
from auv_msgs_py.timebase import period_ns, seconds, steady_ns
from auv_plant_sim.config import (
    NAVIGATION,
    VEHICLE,
    actuator_faults,
    navigation_from_params,
    plant_fault_onset,
    plant_from_params,
    plant_specs,
)


class PlantNode(Node):
    """The plant (see module docstring)."""

    @destroyed_on_failure
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("plant", **kwargs)
        # the vehicle and the navigation preset first: they name and fill the rest of the table
        first = declare(self, [VEHICLE, NAVIGATION])
        self.specs = plant_specs(first["vehicle"], first["navigation.preset"])
        rest = [s for s in self.specs if s not in (VEHICLE, NAVIGATION)]
        vals = {**declare(self, rest), **first}
        self.table = spec_table(self.specs)
        self.plant = plant_from_params(Params("plant", vals, self.table))
        self.add_on_set_parameters_callback(validator(self, self.specs, self._check))
        self.add_post_set_parameters_callback(self._on_changed)
        self.mode = vals["mode"]
        if self.mode == "lockstep" and vals["realtime.enabled"]:
            raise ValueError(
                "realtime.enabled in lock-step: CPU-bound processes at real-time priority would "
                "starve the machine (real-time scheduling is for mode realtime)"
            )
        self.ts = vals["scenario.control_period"]
        self.ts_ns = period_ns(self.ts, "scenario.control_period")
        check_timing(vals["scenario.duration"], self.ts, vals["dt"])  # as auv-ftc sim checks it
        self.n_steps = round(vals["scenario.duration"] / self.ts)
        self.world, self.body = vals["world_frame"].encode(), vals["body_frame"].encode()

        self.pub_clock = publisher(self, contract.CLOCK)
        self.pub_odom = publisher(self, contract.ODOMETRY)
        # with a navigation error, auv/odometry carries the measurement and the truth its topic
        self.measured = self.plant.navigation_spec is not None
        self.pub_truth = publisher(self, contract.TRUTH) if self.measured else None
        self.plant.substeps(self.ts)  # builds the navigation model for the control period
        self._sample: tuple[bytes, bytes | None] = (b"", None)  # sample k's odometry, truth
        self._measured = -1  # the last sample measured
        self.pub_dist = publisher(self, contract.DISTURBANCE)
        self.pub_act = publisher(self, contract.ACTUATORS)
        names = self.plant.actuator_signals()
        self.act_label = ",".join(["stamp_s", *names]).encode() if names else b""
        self.pub_diag = diagnostics_publisher(self)
        # tau from actuator_channel only
        self.guard = SourceGuard(
            self,
            self.pub_diag,
            vals["security.resolve_timeout"],
            [
                (self.pub_clock, contract.CLOCK),
                (self.pub_odom, contract.ODOMETRY),
                *([(self.pub_truth, contract.TRUTH)] if self.pub_truth else []),
                (self.pub_dist, contract.DISTURBANCE),
                (self.pub_act, contract.ACTUATORS),
            ],
        )
        self.guard.subscribe(contract.TAU, self._on_tau)
        self.create_service(Trigger, contract.START_SERVICE, self._on_start)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.state = "waiting"  # waiting | running | finished | diverged
        self.k = 0
        self.stats: dict[str, Any] = {
            "duplicate_tau": 0,
            "unexpected_tau": 0,
            "deadline_misses": 0,
            "resent": 0,
        }
        self._tau = (0.0, 0.0)  # realtime: held input
        self._tau_for = -1  # realtime: stamp of the held tau
        self._sent_at: dict[int, int] = {}  # realtime: stamp -> steady ns of its odometry
        self.latencies_ms: list[float] = []
        self.create_timer(1.0, self._report, clock=self._steady)
        self._sample_sent_at = 0  # steady ns of the last (re)publication of the current sample
        if self.mode == "lockstep":
            self.create_timer(0.2, self._resend_if_stalled, clock=self._steady)
        self._ready_since: int | None = None
        if vals["autostart"]:
            self._autostart = self.create_timer(0.1, self._try_autostart, clock=self._steady)

    # --- parameters: the actuators' and the navigation's faults, live -----------------
    def _check(self, vals: dict[str, Any]) -> None:
        given = Params("plant", vals, self.table)
        actuator_faults(given, self.plant.vehicle)
        if not self.measured and not navigation_from_params(given).is_perfect():
            raise ValueError(
                "navigation: this run reads the truth (started with no navigation error, so "
                "auv/odometry is the truth and there is no auv/truth/odometry): start it with "
                "one to change it live, e.g. --set plant.navigation.preset=nav_grade"
            )

    def _on_changed(self, params: list[Any]) -> None:
        given = Params("plant", values(self, self.specs), self.table)
        self.plant.set_actuator_faults(actuator_faults(given, self.plant.vehicle))  # next step on
        if self.measured and any(p.name.startswith("navigation.") for p in params):
            # from the next sample on: the current one's measurement is published already
            self.plant.set_navigation(navigation_from_params(given), self._measured + 1)
        changed = ", ".join(sorted(p.name for p in params))
        self.get_logger().info(f"parameters changed: {changed}")
        if any(".fault." in p.name for p in params):
            self._announce_faults(given, changed)

    def _announce_faults(self, given: Params, changed: str) -> None:
        """Say on diagnostics from which sample the plant's faults as now set act, and when
        they first act (contract.FAULTS_CHANGED): the run's fault time reads it from the bag.
        """
        acts_ns = self.plant.t_ns  # the actuators': the next step is this sample's
        measured_ns = acts_ns + (self._measured + 1 - self.k) * self.ts_ns  # the navigation's
        onset = plant_fault_onset(given, self.plant.vehicle, seconds(acts_ns), seconds(measured_ns))
        entries = {
            contract.ACTS_FROM_KEY: seconds(acts_ns),
            contract.ONSET_KEY: "none" if onset is None else onset,
            "changed": changed,
        }
        self.pub_diag.publish(
            diagnostic(self, LEVEL_OK, contract.FAULTS_CHANGED, entries, stamp_ns=acts_ns)
        )

    # --- run control ------------------------------------------------------------------
    def _try_autostart(self) -> None:
        """Start once the controller, the reference and the channel are all connected (and
        one more second for discovery to settle in the other direction).
        """
        ready = (
            self.pub_odom.get_subscription_count() >= 1
            and self.count_publishers(contract.TAU.name) >= 1
            and self.count_publishers(contract.REFERENCE.name) >= 1
            and self.count_publishers(contract.MU.name) >= 1
        )
        now = steady_ns()
        if not ready:
            self._ready_since = None
        elif self._ready_since is None:
            self._ready_since = now
        elif now - self._ready_since > 1_000_000_000:
            self._autostart.cancel()
            self.start()

    def _on_start(self, request: Any, response: Any) -> Any:
        lacking = self.unmatched() if self.state == "waiting" else ""
        response.success = self.state == "waiting" and not lacking
        if lacking:
            response.message = f"{contract.START_WAITING}: {lacking}"
        else:
            response.message = "started" if response.success else f"already {self.state}"
        if response.success:
            self.start()
        return response

    def unmatched(self) -> str:
        """Which of the sample's hand-offs has no matched reader yet ('' when none): a sample
        published before its reader matched is lost to it (volatile), and the first ``/clock``
        lost to the reference under load had the channel fail safe before the plant's resend.
        """
        hand_offs = ((self.pub_clock, contract.CLOCK), (self.pub_odom, contract.ODOMETRY))
        lacks = [unmatched_readers(self, pub, topic.subscribers) for pub, topic in hand_offs]
        return "; ".join(lack for lack in lacks if lack)

    def start(self) -> None:
        """Publish the initial sample; in real time, start the wall-clock ticks."""
        self.state = "running"
        self.get_logger().info(f"start: {self.mode}, {self.n_steps} samples of {self.ts} s")
        self._new_sample()
        self._publish_sample()
        if self.mode == "realtime":
            self.create_timer(self.ts, self._tick, clock=self._steady)

    def _new_sample(self) -> None:
        """Sample ``k``'s odometry (and truth), computed once: a resend publishes the same bytes
        (the navigation model draws its errors once per sample, as in ``auv-ftc sim``).
        """
        ns, state = self.plant.t_ns, self.plant.state
        truth = pack_odometry(ns, state, self.world, self.body)
        if not self.measured:
            self._sample = (truth, None)
            return
        seen = self.plant.measure(self.k, measured_state(self.plant.state_list()))
        self._measured = self.k
        self._sample = (pack_odometry(ns, seen, self.world, self.body), truth)

    def _publish_sample(self) -> None:
        ns = self.plant.t_ns
        odometry, truth = self._sample
        self.pub_odom.publish(odometry)
        if self.pub_truth is not None:
            self.pub_truth.publish(truth)
        self.pub_clock.publish(pack_clock(ns))
        self._sample_sent_at = steady_ns()
        if self.mode == "realtime":
            self._sent_at[ns] = self._sample_sent_at

    def _advance(self, tau: tuple[float, float]) -> None:
        ns = self.plant.t_ns
        try:
            self.plant.step(tau, self.ts)
        except (SimulationDiverged, ValueError) as exc:
            self.state = "diverged"
            detail = getattr(exc, "detail", str(exc))
            self.get_logger().error(f"diverged at t={self.plant.t:.4f} s: {detail}")
            self.pub_diag.publish(
                diagnostic(self, LEVEL_ERROR, f"diverged: {detail}", {"t": self.plant.t}, ns)
            )
            return
        self.k += 1
        done = self.k >= self.n_steps
        if not done:
            self._new_sample()
            self._publish_sample()  # the next sample first: it is on the critical path
        d = self.plant.last_disturbance
        self.pub_dist.publish(pack_wrench(ns, (d[0], d[2]), self.body, force_y=d[1]))
        if self.act_label:  # the vehicle's actuators over the period just integrated
            record = [seconds(ns), *self.plant.actuator_record()]
            self.pub_act.publish(pack_labelled(self.act_label, record))
        if done:
            self.state = "finished"
            self.pub_diag.publish(
                diagnostic(self, LEVEL_OK, "finished", self._summary(), self.plant.t_ns)
            )

    # --- lock-step --------------------------------------------------------------------
    RESEND_AFTER_NS = 1_000_000_000

    def _resend_if_stalled(self) -> None:
        """A volatile sample published before a reader had matched is lost for that reader:
        after a second without the sample's tau, publish the same sample again. Every node
        computes a stamp once and answers a repeat with what it already sent, so a resend never
        changes the run (docs/interfaces.md).
        """
        if self.state != "running":
            return
        if steady_ns() - self._sample_sent_at > self.RESEND_AFTER_NS:
            self.stats["resent"] += 1
            self.get_logger().warning(f"no tau for t={self.plant.t:.3f} s after 1 s: resending")
            self._publish_sample()

    def _on_tau(self, data: bytes) -> None:
        ns, w = unpack_wrench(data)
        tau = (w[0], w[5])
        if self.mode == "realtime":
            if ns > self._tau_for:
                self._tau, self._tau_for = tau, ns
                sent = self._sent_at.pop(ns, None)
                if sent is not None:
                    self.latencies_ms.append((steady_ns() - sent) / 1e6)
            return
        if self.state != "running":
            return
        if ns == self.plant.t_ns:
            self._advance(tau)
        elif ns < self.plant.t_ns:
            self.stats["duplicate_tau"] += 1
        else:
            self.stats["unexpected_tau"] += 1
            self.get_logger().error(f"tau for a future sample {ns} ns (now {self.plant.t_ns} ns)")

    # --- real time --------------------------------------------------------------------
    def _tick(self) -> None:
        if self.state != "running":
            return
        if self._tau_for < self.plant.t_ns:
            self.stats["deadline_misses"] += 1
        self._sent_at = {
            k: v for k, v in self._sent_at.items() if k >= self.plant.t_ns - 100 * self.ts_ns
        }
        self._advance(self._tau)

    def _summary(self, final: bool = True) -> dict[str, Any]:
        """The run's counts; with ``final``, the latency statistics too (sorting every latency
        is milliseconds by the end of a long run: not in the 1 Hz report, whose callback would
        delay the next tick).
        """
        out: dict[str, Any] = {
            "t": self.plant.t,
            "samples": self.k,
            **self.stats,
            **self.guard.stats(),
        }
        if final and self.latencies_ms:
            lat = sorted(self.latencies_ms)
            out["latency_median_ms"] = statistics.median(lat)
            out["latency_p99_ms"] = lat[min(len(lat) - 1, int(0.99 * len(lat)))]
            out["latency_max_ms"] = lat[-1]
        return out

    def _report(self) -> None:
        level = LEVEL_WARN if self.stats["unexpected_tau"] else LEVEL_OK
        if self.state == "running":
            self.pub_diag.publish(
                diagnostic(self, level, "running", self._summary(final=False), self.plant.t_ns)
            )

    def on_shutdown(self) -> None:
        """A last report when stopped mid-run (Ctrl-C), so the record has the final counts and
        latencies, not the last 1 Hz report (or none, in a run shorter than a second).
        """
        if self.state == "running":
            self.pub_diag.publish(
                diagnostic(self, LEVEL_OK, "stopped", self._summary(), self.plant.t_ns)
            )


def main(args: list[str] | None = None) -> int:
    """``ros2 run auv_plant_sim plant``."""
    return run(PlantNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
