"""Supervision: the launcher's own rclpy node waits until every topic of the contract has its
publisher and subscribers, injects the scenario's faults through the actuator channel's
``fault.*`` parameters, calls ``plant/start`` and watches ``diagnostics`` to the end of the run
(see :mod:`auv_ftc_ros.apps.launcher` for the exit codes).
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from auv_ftc_ros.apps.launcher.codes import EXIT_CONFIG, EXIT_NO_GRAPH, EXIT_NODE_DIED, LaunchError
from auv_ftc_ros.apps.launcher.graph import Graph, check_alive, death_note, discovery_range
from auv_ftc_ros.builders.recording.run_facts import run_diagnostic
from auv_msgs_py import contract

STALL_S = 30.0  # wall seconds without simulated progress before the run is declared stalled
# s past failsafe.timeout a dead controller's run waits, at most, for the channel to fail safe
FAILSAFE_WAIT_S = 10.0
# s without growth in the recorder's counts before a finished run stops waiting for its record
RECORD_QUIET_S = 5.0
# s without growth before a finished run whose plant resent a sample has its record (4 reports)
RESENT_SETTLE_S = 1.0
# the topics whose writers must have matched the recorder's readers before the plant starts: a
# volatile sample published before is lost to the bag
HANDED_OFF = (contract.CLOCK, *contract.PER_SAMPLE)


# --- supervision --------------------------------------------------------------------------


@dataclass
class Recording:
    """The launcher's view of the run: plant state, simulated time reached, event log."""

    events: list[dict[str, Any]] = field(default_factory=list)
    plant_status: str = "waiting"
    plant_summary: dict[str, str] = field(default_factory=dict)
    sim_time: float = 0.0
    recorder_ready: bool = False
    recorded: dict[str, int] = field(default_factory=dict)  # the recorder's counts, by topic
    resolved: set[str] = field(default_factory=set)  # nodes ready (sources named, writers matched)
    # node -> its writers' topics -> the nodes whose readers they matched (contract.READERS)
    readers: dict[str, dict[str, set[str]]] = field(default_factory=dict)
    resolving: dict[str, dict[str, str]] = field(default_factory=dict)  # node -> what it lacks
    violation: str = ""  # the first contract violation a node reported
    run_cpu_s: dict[str, float] = field(default_factory=dict)  # process -> CPU s from start to end
    # node -> what it announced of its real-time request (realtime.*: policy, refused, ...)
    realtime: dict[str, dict[str, str]] = field(default_factory=dict)
    scheduling: dict[str, dict[str, Any]] = field(default_factory=dict)  # process -> at start

    def event(self, kind: str, **info: Any) -> None:
        """Log an event with the wall-clock time of its receipt (launcher only)."""
        self.events.append({"kind": kind, "wall_time": time.time(), **info})


class Supervisor:
    """The launcher's own rclpy node (in the graph's namespace, on its domain): waits for the
    graph, injects faults, starts the plant, watches ``diagnostics`` and puts the run facts on it
    for the recorder.
    """

    def __init__(
        self, rec: Recording, domain_id: int, namespace: str = "", external: Sequence[str] = ()
    ) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        from auv_msgs_py.node_tools import init_context, publisher, subscription

        self.domain_id = domain_id

        self.rclpy = rclpy
        self.namespace = contract.normalize_namespace(namespace)
        self.rec = rec
        self._name = {
            n: contract.resolve(n, self.namespace) for n in (*contract.NODES, contract.RECORDER)
        }
        self.node: Any = None
        self.executor: Any = None
        self.context = rclpy.Context()
        # the launcher handles SIGINT itself (a flag), so cleanup is never cut short
        init_context(
            self.context,
            domain_id,
            discovery_range(external),
            signal_handler_options=SignalHandlerOptions.NO,
        )
        try:
            self.node = rclpy.create_node(
                contract.SUPERVISOR, namespace=self.namespace or "/", context=self.context
            )
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
            subscription(self.node, contract.DIAGNOSTICS, self._on_diag, raw=False)
            self.pub_diag = publisher(self.node, contract.DIAGNOSTICS)
        except BaseException:
            self.close()  # nothing of it left for the garbage collector (auv_msgs_py.lifecycle)
            raise

    def publish_run(self, message: str, values: dict[str, Any], last: bool = False) -> None:
        """Run facts on ``diagnostics``, for the bag (``run_info`` / ``run_end``). The recorder's
        reader is matched (:meth:`wait_for_nodes`) and the writer reliable: only the ``last``
        facts, after which the writer goes, wait for the recorder to have them.
        (``wait_for_all_acked`` is no quicker: acknowledgements wait for a heartbeat, 1.5-2 s.)
        """
        self.pub_diag.publish(run_diagnostic(message, values, namespace=self.namespace))
        if last:
            self.spin(0.3)

    def _on_diag(self, msg: Any) -> None:
        plant, channel = self._name["plant"], self._name["actuator_channel"]
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            if st.name == plant and "t" in values:
                self.rec.sim_time = float(values["t"])  # progress, from the plant's 1 Hz report
            if st.name == plant and st.message == "finished":
                self.rec.plant_status = "finished"
                self.rec.plant_summary = {"message": st.message, **values}
            elif st.name in self._name.values() and st.message.startswith("diverged"):
                self.rec.plant_status = "diverged"  # the plant's or the controller's
                self.rec.plant_summary = {"message": f"{st.name}: {st.message}", **values}
            if st.name == self._name[contract.RECORDER] and st.message == "ready":
                self.rec.recorder_ready = True
                self.rec.recorded = {k: int(v) for k, v in values.items() if v.isdigit()}
            if st.message == contract.SOURCES_RESOLVED:
                asked = {k: v for k, v in values.items() if k.startswith("realtime.")}
                if asked:
                    self.rec.realtime[st.name] = asked
                self.rec.resolved.add(st.name)
                self.rec.resolving.pop(st.name, None)
                self.rec.readers.setdefault(st.name, {}).update(
                    (k.removeprefix(contract.READERS), set(v.split()))
                    for k, v in values.items()
                    if k.startswith(contract.READERS)
                )
            elif st.message == contract.RESOLVING_SOURCES:
                self.rec.resolving[st.name] = values
            if st.name == channel and st.message.startswith("fail-safe"):
                self.rec.event("failsafe", node=st.name, message=st.message, **values)
            if st.message.startswith("contract violation") and not self.rec.violation:
                self.rec.violation = f"{st.name}: {st.message}"
                self.rec.event("contract_violation", node=st.name, message=st.message)
            if st.message.startswith("foreign publisher"):  # any node's pinned reader
                self.rec.event(
                    "foreign_publisher", reported_by=st.name, message=st.message, **values
                )

    def spin(self, seconds_: float) -> None:
        """Process callbacks for about ``seconds_``."""
        end = time.monotonic() + seconds_
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def missing(self) -> list[str]:
        """What the graph still lacks: publishers, subscribers, nodes (empty when connected)."""
        out = []
        for t in contract.TOPICS:
            name = contract.resolve(t.name, self.namespace)
            required = t.publisher in contract.NODES and t not in contract.OPTIONAL
            if required and self.node.count_publishers(name) < 1:
                out.append(f"{name} has no publisher ({t.publisher})")
            wanted = len(t.subscribers) + 1  # + the recorder
            if t is contract.DIAGNOSTICS:
                wanted = 2  # the recorder and this supervisor
            if t is not contract.CLOCK and self.node.count_subscribers(name) < wanted:
                who = ", ".join((*t.subscribers, contract.RECORDER))
                out.append(f"{name} lacks subscribers ({who})")
        present = {contract.resolve(n, ns) for n, ns in self.node.get_node_names_and_namespaces()}
        out += [f"node {n} not discovered" for n in self._name.values() if n not in present]
        return out

    def wait_for_graph(self, timeout: float, graph: Graph, stop: dict[str, Any]) -> None:
        """Until every contract topic has its publisher and subscribers (and every node is up)."""
        deadline = time.monotonic() + timeout
        missing: list[str] = []
        while time.monotonic() < deadline:
            if stop["signal"] is not None:
                raise KeyboardInterrupt
            check_alive(graph)
            missing = self.missing()
            if not missing:
                return
            self.spin(0.1)
        raise LaunchError(
            "graph not connected after {:.0f} s: {}".format(timeout, "; ".join(missing)),
            EXIT_NO_GRAPH,
        )

    def wait_for_nodes(
        self, timeout: float, nodes: Sequence[str], stop: dict[str, Any], settle: bool = False
    ) -> None:
        """Until the recorder has matched a publisher on every per-sample topic and every node
        in ``nodes`` is ready (``sources resolved``, see
        :class:`auv_msgs_py.node_tools.SourceGuard`: its sources' node names known, so a first
        sample is never held, and each of its writers matched to its readers, the recorder's
        among them, so none of the first samples is lost to the bag). ``settle``: half a second
        more for writers nobody reports on (an ``--exec`` node's).
        """
        deadline = time.monotonic() + timeout
        names = {self._name[n]: n for n in nodes}
        while True:
            waiting = [why for full, n in names.items() if (why := self._not_ready(full, n))]
            hears_us = self._recorder_hears_us()
            if self.rec.recorder_ready and hears_us and not waiting:
                break
            if stop["signal"] is not None:
                raise KeyboardInterrupt
            if time.monotonic() > deadline:
                if not self.rec.recorder_ready:
                    waiting.insert(0, "the recorder did not match every topic")
                elif not hears_us:
                    topic = contract.DIAGNOSTICS.name
                    waiting.insert(0, f"the recorder's {topic} reader is not matched")
                raise LaunchError(
                    f"graph not ready after {timeout:.0f} s: " + "; ".join(waiting), EXIT_NO_GRAPH
                )
            self.spin(0.1)
        if settle:
            self.spin(0.5)

    def _not_ready(self, full: str, node: str) -> str:
        """What node ``node`` (full name ``full``) still lacks before the plant starts ('' when
        nothing), from its last announcement.
        """
        if full not in self.rec.resolved:
            lacks = self.rec.resolving.get(full)
            if not lacks:
                return f"{full} did not report its sources"
            return f"{full} lacks " + ", ".join(f"{t}: {w}" for t, w in lacks.items())
        matched = self.rec.readers.get(full, {})
        unmatched = [
            t.name
            for t in HANDED_OFF
            if t.publisher == node
            and (t not in contract.OPTIONAL or t.name in matched)  # an optional one if written
            and contract.RECORDER not in matched.get(t.name, set())
        ]
        if unmatched:
            return f"{full}'s writers of {', '.join(unmatched)} have not matched the recorder"
        return ""

    def _recorder_hears_us(self) -> bool:
        """Whether the recorder's reader of ``diagnostics`` is matched to our writer, so the
        run facts published next reach the bag (the topic is volatile: a sample published
        before the match is lost to it, as a bag without ``run_info`` once showed under load).
        Every reader the graph lists must be matched, the recorder's among them.
        """
        from auv_msgs_py.node_tools import unmatched_readers

        return not unmatched_readers(self.node, self.pub_diag, [contract.RECORDER])

    def wait_for_record(self, stop: dict[str, Any]) -> None:
        """After the plant finished: until the recorder has every sample the plant published on
        each per-sample topic (its counts on ``diagnostics``, every
        :data:`auv_ftc_ros.nodes.recorder.REPORT_PERIOD_S`), so that
        stopping the graph loses none in flight (a reader that lags, as across containers, once
        lost the run's last second that way), and when the plant resent a sample, until they
        have not grown for :data:`RESENT_SETTLE_S`; at most :data:`RECORD_QUIET_S` after its
        counts stop growing (collection then says what the bag misses).
        """
        samples = int(self.rec.plant_summary.get("samples", "0"))
        # a sample the plant resent is recorded twice (each node answers the repeat again), so
        # the counts reach the plant's before the last samples are in: then they must also stop
        # growing for a while
        settle = RESENT_SETTLE_S if int(self.rec.plant_summary.get("resent", "0")) else 0.0
        names = [
            contract.resolve(t.name, self.namespace)
            for t in contract.PER_SAMPLE
            if t not in contract.OPTIONAL
        ]
        # a navigation error: the plant announced a writer of the truth (as _not_ready reads it;
        # a stranger's publisher on that topic is not one)
        if contract.TRUTH.name in self.rec.readers.get(self._name["plant"], {}):
            names.append(contract.resolve(contract.TRUTH.name, self.namespace))
        last: list[int] = []
        start = quiet_since = time.monotonic()
        complete = False
        while True:
            if stop["signal"] is not None:
                raise KeyboardInterrupt
            counts = [self.rec.recorded.get(n, 0) for n in names]  # not diagnostics: it grows
            now = time.monotonic()
            if counts != last:
                last, quiet_since = counts, now
            if all(c >= samples for c in counts) and now - quiet_since >= settle:
                complete = True
                break
            if now - quiet_since > RECORD_QUIET_S:
                break
            self.spin(0.05)
        waited = round(time.monotonic() - start, 3)
        self.rec.event("record_wait", samples=samples, complete=complete, waited_s=waited)

    def set_parameters(self, node: str, params: dict[str, Any], timeout: float = 10.0) -> None:
        """Set parameters on ``node`` atomically through its standard service."""
        from rcl_interfaces.srv import SetParametersAtomically
        from rclpy.parameter import Parameter

        service = f"{self._name[node]}/set_parameters_atomically"
        cli = self.node.create_client(SetParametersAtomically, service)
        if not cli.wait_for_service(timeout_sec=timeout):
            raise LaunchError(f"{self._name[node]} offers no parameter service", EXIT_NO_GRAPH)
        req = SetParametersAtomically.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in params.items()]
        )
        res = self._call(cli, req, timeout)
        if not res.result.successful:
            raise LaunchError(
                f"{self._name[node]} refused {sorted(params)}: {res.result.reason}", EXIT_CONFIG
            )

    def start_plant(self, timeout: float = 10.0) -> None:
        """Call ``plant/start``, again while the plant waits for its readers (its writers'
        side of the matching, which only the plant sees) for up to ``timeout``.
        """
        from std_srvs.srv import Trigger

        cli = self.node.create_client(Trigger, contract.START_SERVICE)
        if not cli.wait_for_service(timeout_sec=timeout):
            raise LaunchError(f"{cli.srv_name} not available", EXIT_NO_GRAPH)
        deadline = time.monotonic() + timeout
        while True:
            res = self._call(cli, Trigger.Request(), timeout)
            if res.success:
                return
            if not res.message.startswith(contract.START_WAITING):
                raise LaunchError(f"plant refused to start: {res.message}", EXIT_CONFIG)
            if time.monotonic() > deadline:
                raise LaunchError(f"the plant's {res.message}", EXIT_NO_GRAPH)
            self.spin(0.05)

    def _call(self, cli: Any, req: Any, timeout: float) -> Any:
        fut = cli.call_async(req)
        deadline = time.monotonic() + timeout
        while not fut.done():
            if time.monotonic() > deadline:
                raise LaunchError(f"no answer from {cli.srv_name}", EXIT_NO_GRAPH)
            self.executor.spin_once(timeout_sec=0.05)
        return fut.result()

    def close(self) -> None:
        """Shut the executor down, destroy the node and shut the context down (what of them
        was made: :meth:`__init__` closes a half-built supervisor too).
        """
        from auv_msgs_py import lifecycle

        lifecycle.close(self.executor, self.node, self.context)


def _failed_safe(rec: Recording) -> bool:
    """Whether the actuator channel has reported a fail-safe since a node died."""
    died = next(i for i, e in enumerate(rec.events) if e["kind"] == "node_died")
    return any(e["kind"] == "failsafe" for e in rec.events[died:])


def supervise(
    sup: Supervisor,
    graph: Graph,
    stop: dict[str, Any],
    failsafe_timeout: float,
    progress: Callable[[float], None] | None = None,
) -> None:
    """Watch a started run until the plant reports ``finished`` or ``diverged``.

    Raises:
        KeyboardInterrupt: on SIGINT / SIGTERM (a flag set by the caller's handler).
        LaunchError: a node died (after ``failsafe.timeout`` + 1 s, so the fail-safe shows in
            the record; a dead controller's run also waits for the channel's fail-safe, up to
            :data:`FAILSAFE_WAIT_S` more) or
            the simulated time stopped advancing for :data:`STALL_S`.

    """
    rec = sup.rec
    dead: str | None = None
    grace_end = cap = 0.0
    progress_at, last_t = time.monotonic(), -1.0
    while rec.plant_status in ("waiting", "running"):
        sup.spin(0.1)
        if stop["signal"] is not None:
            raise KeyboardInterrupt
        if progress is not None:
            progress(rec.sim_time)
        if rec.violation:
            raise LaunchError(rec.violation, EXIT_NO_GRAPH)
        if rec.sim_time > last_t:
            progress_at, last_t = time.monotonic(), rec.sim_time
        elif time.monotonic() - progress_at > STALL_S:
            raise LaunchError(
                f"no progress for {STALL_S:.0f} s at t={rec.sim_time:.2f} s (see the nodes' logs)",
                EXIT_NO_GRAPH,
            )
        if dead is None:
            for name, p in graph.watched.items():
                if p.poll() is not None:
                    dead = name
                    rec.event("node_died", node=name, exit_code=p.returncode)
                    # the channel fails safe once failsafe.timeout passes without a mu; a
                    # loaded host can take longer than that to run its watchdog and to tell
                    # us, so a dead controller's run waits for the fail-safe (to a cap)
                    grace_end = time.monotonic() + failsafe_timeout + 1.0
                    cap = time.monotonic() + failsafe_timeout + FAILSAFE_WAIT_S
                    break
        elif time.monotonic() > grace_end and (
            dead != "controller" or _failed_safe(rec) or time.monotonic() > cap
        ):
            rc = graph.watched[dead].returncode
            how = (
                f"signal {signal.Signals(-rc).name}"
                if rc is not None and rc < 0
                else (f"exit code {rc}")
            )
            raise LaunchError(
                f"node '{dead}' died ({how}) at t={rec.sim_time:.2f} s{death_note(graph, dead)}",
                EXIT_NODE_DIED,
            )
