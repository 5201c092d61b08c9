"""The engine of ``auv-ftc sil``: bring the node graph up as separate OS processes, supervise one
run over DDS, and collect what crossed the graph into the same ``metrics.json`` /
``timeseries.npz`` as ``auv-ftc sim``. Three parts, one per stage:

- bring-up (:class:`Graph`): write ``DIR/params.yaml`` (the scenario with the run's choices, in
  exact ROS types), start ``plant``, ``reference``, ``actuator_channel``, ``controller`` and the
  ``recorder`` (logs in ``DIR/logs/``), each with the environment it needs (own
  ``ROS_DOMAIN_ID``, discovery on this host), optionally under a namespace;
- supervision (:class:`Supervisor`, :func:`supervise`): the launcher's own rclpy node waits until
  every topic of the contract has its publisher and subscribers, injects the scenario's faults
  through the actuator channel's ``fault.*`` parameters (so they appear on
  ``/parameter_events``), calls ``plant/start`` and watches ``diagnostics`` until the plant
  reports ``finished`` or ``diverged`` (exit 0), Ctrl-C (130), a node dies (3, naming it; the run
  goes on for the actuator channel's fail-safe timeout first, so the fail-safe shows in the
  record) or nothing advances (4);
- collection (:func:`collect`): read the recorder's bag through the same code as
  ``auv-ftc analyze``, so the live ``metrics.json`` and the bag's agree by construction.

Wall-clock stamps here are for the launcher's event log only; no control code reads them.
"""

from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from auv_ftc_ros.analysis.bag_run import BagRun, analyze_bag
from auv_ftc_ros.offline import save_series, write_json
from auv_ftc_ros.recording.run_facts import RUN_END, RUN_INFO, run_diagnostic
from auv_ftc_ros.scenario import (
    FAULT_SPEC_FIELDS,
    Scenario,
    build_trajectory,
    fault_spec,
    fault_time,
)
from auv_msgs_py import contract as c
from auv_msgs_py.params import ScenarioError

NODE_MODULES = {
    "plant": "auv_plant_sim.plant_node",
    "reference": "auv_ftc_ros.nodes.reference",
    "actuator_channel": "auv_ftc_ros.nodes.actuator_channel",
    "controller": "auv_ftc_ros.nodes.controller",
}
RECORDER_MODULE = "auv_ftc_ros.nodes.recorder"
PINNED_NODES = ("plant", "actuator_channel", "controller")  # the reference subscribes nothing
STALL_S = 30.0  # wall seconds without simulated progress before the run is declared stalled
EXIT_OK, EXIT_CONFIG, EXIT_NODE_DIED, EXIT_NO_GRAPH, EXIT_INTERNAL = 0, 2, 3, 4, 5
EXIT_BAD_RECORD = 6  # it ran to the end, but the record is not what the controller did
EXIT_INTERRUPTED = 130
DISCOVERY_RANGE = "LOCALHOST"  # no participant of a graph leaves this host


class LaunchError(RuntimeError):
    """The graph could not be brought up or run; the message says why."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


def pick_domain_id() -> int:
    """``ROS_DOMAIN_ID`` from the environment, else a random one in 100..199 (0 is other users')."""
    env = os.environ.get("ROS_DOMAIN_ID")
    return int(env) if env else random.randint(100, 199)


def child_environment(domain_id: int) -> dict[str, str]:
    """The environment of every process of the graph: this one's, on ``domain_id``, discovery on
    this host only.
    """
    return dict(
        os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE=DISCOVERY_RANGE
    )


def prepare(scenario: Scenario, mode: str) -> tuple[Scenario, dict[str, Any]]:
    """The node-side scenario and the fault parameters to inject once the graph is up.

    Scheduled faults are switched off in the file and set through the parameter service instead
    (with their start times, so they act at exactly the scheduled sample). The controller's
    ``ref_speed`` is filled from the reference when the file does not give it. Values get their
    parameters' exact ROS types.
    """
    sets = [f"plant.mode={mode}"]
    if not scenario.params("controller").get("ref_speed"):
        traj = build_trajectory(scenario.params("reference"))
        sets.append(f"controller.ref_speed={max(traj.max_speed, 1e-6)!r}")
    ap = scenario.params("actuator_channel")
    enabled = [ch for ch in c.CHANNELS if ap.get(f"fault.{ch}.enabled")]
    sets += [f"actuator_channel.fault.{ch}.enabled=false" for ch in enabled]
    inject = {}
    for ch in enabled:  # the full spec (defaults filled, ROS types: 40 -> 40.0)
        spec = fault_spec(ap, ch)
        inject.update({f"fault.{ch}.{name}": getattr(spec, name) for name in FAULT_SPEC_FIELDS})
    node_scn = scenario.with_overrides(sets).typed()
    node_scn.sections.setdefault("/**", {})["use_sim_time"] = True  # every node on /clock
    return node_scn, inject


# --- bring-up -----------------------------------------------------------------------------


def _die_with_parent() -> None:
    """In the child: get SIGTERM when the launcher dies, even by SIGKILL (Linux), so no node
    outlives it.
    """
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _stop(
    procs: dict[str, subprocess.Popen[bytes]], timeout: float = 10.0
) -> dict[str, int | None]:
    """SIGINT every child, then SIGKILL what is left (-9 in the exit codes; a node's log then
    shows where its teardown hung: node_tools.run); exit codes by node.
    """
    for p in procs.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout
    for p in procs.values():
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    return {n: p.returncode for n, p in procs.items()}


class Graph:
    """The node processes of one run and the recorder.

    Args:
        out: the run directory (``logs/``, ``bag/`` and ``pids.json`` go there).
        params_file: the params file every node loads.
        env: their environment (:func:`child_environment`).
        namespace: the graph's namespace (``''``: the root, today's names).
        commands: executables replacing nodes (``--exec NODE=COMMAND``).
        mu_sources: the channel's ``security.mu_sources``, which the recorder pins ``mu`` to.
        foxglove: ``(host, port)`` of the live view's server (hosted by the recorder), or
            ``None``.

    """

    def __init__(
        self,
        out: Path,
        params_file: Path,
        env: dict[str, str],
        namespace: str = "",
        commands: dict[str, list[str]] | None = None,
        mu_sources: Sequence[str] = ("controller",),
        foxglove: tuple[str, int] | None = None,
    ) -> None:
        self.out, self.params_file, self.env = out, params_file, env
        self.foxglove = foxglove
        self.mu_sources = list(mu_sources)
        self.namespace = c.normalize_namespace(namespace)
        self.commands = commands or {}
        self.nodes: dict[str, subprocess.Popen[bytes]] = {}
        self.recorder: subprocess.Popen[bytes] | None = None

    def ros_args(self, name: str) -> list[str]:
        """``--ros-args`` of node ``name``: its name, the graph's namespace and clock."""
        args = ["--ros-args", "-r", f"__node:={name}"]
        if self.namespace:
            args += ["-r", f"__ns:={self.namespace}", *c.clock_remap(self.namespace)]
        return args

    def _popen(self, name: str, cmd: list[str]) -> subprocess.Popen[bytes]:
        log = (self.out / "logs" / f"{name}.log").open("wb")
        return subprocess.Popen(
            cmd, stdout=log, stderr=subprocess.STDOUT, env=self.env, preexec_fn=_die_with_parent
        )

    def start(self) -> None:
        """Start the recorder and the four nodes; ``pids.json`` names their process ids.

        Raises:
            ScenarioError: for a command that cannot start (everything started is stopped).

        """
        (self.out / "logs").mkdir(parents=True, exist_ok=True)
        bag = self.out / "bag"
        view = []  # the live view runs in the recorder, which reads every topic anyway
        if self.foxglove is not None:
            host, port = self.foxglove
            view = [
                "-p",
                "foxglove.enabled:=true",
                "-p",
                f"foxglove.host:={host}",
                "-p",
                f"foxglove.port:={port}",
            ]
        self.recorder = self._popen(
            c.RECORDER,
            [
                sys.executable,
                "-m",
                RECORDER_MODULE,
                *self.ros_args(c.RECORDER),
                "-p",
                f"output:={bag}",
                "-p",
                f"security.mu_sources:={json.dumps(self.mu_sources)}",
                *view,
            ],
        )
        for name, module in NODE_MODULES.items():
            exe = self.commands.get(name) or [sys.executable, "-m", module]
            try:
                self.nodes[name] = self._popen(
                    name, [*exe, *self.ros_args(name), "--params-file", str(self.params_file)]
                )
            except OSError as exc:  # e.g. an --exec command that does not exist
                self.stop()
                raise ScenarioError(f"cannot start node '{name}': {exc}") from None
        pids: dict[str, Any] = {n: p.pid for n, p in self.watched.items()}
        pids["domain_id"] = int(self.env["ROS_DOMAIN_ID"])
        (self.out / "pids.json").write_text(json.dumps(pids))

    def foxglove_url(self, timeout: float = 20.0) -> str:
        """``ws://HOST:PORT`` once the live view (in the recorder) listens, from its log.

        Raises:
            LaunchError: the server did not start within ``timeout``.

        """
        log = self.out / "logs" / f"{c.RECORDER}.log"
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            url = foxglove_url_in(log)
            if url:
                return url
            if self.recorder is None or self.recorder.poll() is not None:
                break
            time.sleep(0.1)
        raise LaunchError(
            f"the foxglove server did not start{death_note(self, c.RECORDER)}", EXIT_NO_GRAPH
        )

    @property
    def pinned(self) -> list[str]:
        """The graph's own nodes that pin their subscriptions (an ``--exec`` node may not)."""
        return [n for n in (*PINNED_NODES, c.RECORDER) if n not in self.commands]

    @property
    def watched(self) -> dict[str, subprocess.Popen[bytes]]:
        """Every process of the run by name, the recorder included."""
        recorder = {c.RECORDER: self.recorder} if self.recorder is not None else {}
        return {**self.nodes, **recorder}

    def stop_nodes(self) -> dict[str, int | None]:
        """Stop the four nodes (the recorder goes on); their exit codes."""
        return _stop(self.nodes)

    def stop(self) -> dict[str, int | None]:
        """Stop everything; the recorder last and with time to close the bag."""
        codes = self.stop_nodes()
        if self.recorder is not None:
            codes[c.RECORDER] = _stop({c.RECORDER: self.recorder}, timeout=20.0)[c.RECORDER]
        return codes


# --- supervision --------------------------------------------------------------------------


@dataclass
class Recording:
    """The launcher's view of the run: plant state, simulated time reached, event log."""

    events: list[dict[str, Any]] = field(default_factory=list)
    plant_status: str = "waiting"
    plant_summary: dict[str, str] = field(default_factory=dict)
    sim_time: float = 0.0
    recorder_ready: bool = False
    resolved: set[str] = field(default_factory=set)  # nodes whose pinned sources are named
    resolving: dict[str, dict[str, str]] = field(default_factory=dict)  # node -> what it lacks
    violation: str = ""  # the first contract violation a node reported

    def event(self, kind: str, **info: Any) -> None:
        """Log an event with the wall-clock time of its receipt (launcher only)."""
        self.events.append({"kind": kind, "wall_time": time.time(), **info})


class Supervisor:
    """The launcher's own rclpy node (in the graph's namespace, on its domain): waits for the
    graph, injects faults, starts the plant, watches ``diagnostics`` and puts the run facts on it
    for the recorder.
    """

    def __init__(self, rec: Recording, domain_id: int, namespace: str = "") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        from auv_msgs_py.node_tools import init_context

        self.rclpy = rclpy
        self.namespace = c.normalize_namespace(namespace)
        self.context = rclpy.Context()
        # the launcher handles SIGINT itself (a flag), so cleanup is never cut short
        init_context(
            self.context,
            domain_id,
            DISCOVERY_RANGE,
            signal_handler_options=SignalHandlerOptions.NO,
        )
        self.node = rclpy.create_node(
            c.SUPERVISOR, namespace=self.namespace or "/", context=self.context
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.rec = rec
        from auv_msgs_py.node_tools import publisher, subscription

        subscription(self.node, c.DIAGNOSTICS, self._on_diag, raw=False)
        self.pub_diag = publisher(self.node, c.DIAGNOSTICS)
        self._name = {n: c.resolve(n, self.namespace) for n in (*c.NODES, c.RECORDER)}

    def publish_run(self, message: str, values: dict[str, Any]) -> None:
        """Run facts on ``diagnostics``, for the bag (``run_info`` / ``run_end``)."""
        self.pub_diag.publish(run_diagnostic(message, values, namespace=self.namespace))
        self.spin(0.3)  # let the recorder have it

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
            if st.name == self._name[c.RECORDER] and st.message == "ready":
                self.rec.recorder_ready = True
            if st.message == c.SOURCES_RESOLVED:
                self.rec.resolved.add(st.name)
                self.rec.resolving.pop(st.name, None)
            elif st.message == c.RESOLVING_SOURCES:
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
        for t in c.TOPICS:
            name = c.resolve(t.name, self.namespace)
            required = t.publisher in c.NODES and t not in c.OPTIONAL
            if required and self.node.count_publishers(name) < 1:
                out.append(f"{name} has no publisher ({t.publisher})")
            wanted = len(t.subscribers) + 1  # + the recorder
            if t is c.DIAGNOSTICS:
                wanted = 2  # the recorder and this supervisor
            if t is not c.CLOCK and self.node.count_subscribers(name) < wanted:
                who = ", ".join((*t.subscribers, c.RECORDER))
                out.append(f"{name} lacks subscribers ({who})")
        present = {c.resolve(n, ns) for n, ns in self.node.get_node_names_and_namespaces()}
        out += [f"node {n} not discovered" for n in self._name.values() if n not in present]
        return out

    def wait_for_graph(self, timeout: float, graph: Graph, stop: dict[str, Any]) -> None:
        """Until every contract topic has its publisher and subscribers (and every node is up)."""
        deadline = time.monotonic() + timeout
        missing: list[str] = []
        while time.monotonic() < deadline:
            if stop["signal"] is not None:
                raise KeyboardInterrupt
            _check_alive(graph)
            missing = self.missing()
            if not missing:
                return
            self.spin(0.1)
        raise LaunchError(
            "graph not connected after {:.0f} s: {}".format(timeout, "; ".join(missing)),
            EXIT_NO_GRAPH,
        )

    def wait_for_nodes(self, timeout: float, pinned: Sequence[str], stop: dict[str, Any]) -> None:
        """Until the recorder has matched a publisher on every per-sample topic and every node
        in ``pinned`` knows its sources' node names (``sources resolved``: a first sample is then
        never held, see :class:`auv_msgs_py.node_tools.SourceGuard`), then half a second for the
        writers' side of the matching.
        """
        deadline = time.monotonic() + timeout
        names = {self._name[n]: n for n in pinned}
        while True:
            waiting = [n for n in names if n not in self.rec.resolved]
            hears_us = self._recorder_hears_us()
            if self.rec.recorder_ready and hears_us and not waiting:
                break
            if stop["signal"] is not None:
                raise KeyboardInterrupt
            if time.monotonic() > deadline:
                lacks = [
                    f"{n} lacks " + ", ".join(f"{t}: {w}" for t, w in self.rec.resolving[n].items())
                    if self.rec.resolving.get(n)
                    else f"{n} did not report its sources"
                    for n in waiting
                ]
                if not self.rec.recorder_ready:
                    lacks.insert(0, "the recorder did not match every topic")
                elif not hears_us:
                    lacks.insert(0, f"the recorder's {c.DIAGNOSTICS} reader is not matched")
                raise LaunchError(
                    f"graph not ready after {timeout:.0f} s: " + "; ".join(lacks), EXIT_NO_GRAPH
                )
            self.spin(0.1)
        self.spin(0.5)

    def _recorder_hears_us(self) -> bool:
        """Whether the recorder's reader of ``diagnostics`` is matched to our writer, so the
        run facts published next reach the bag (the topic is volatile: a sample published
        before the match is lost to it, as a bag without ``run_info`` once showed under load).
        Every reader the graph lists must be matched, the recorder's among them.
        """
        infos = self.node.get_subscriptions_info_by_topic(self.pub_diag.topic_name)
        recorder = self._name[c.RECORDER]
        listed = any(
            c.resolve(i.node_name, i.node_namespace.rstrip("/")) == recorder for i in infos
        )
        return listed and self.pub_diag.get_subscription_count() >= len(infos)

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
        """Call ``plant/start``."""
        from std_srvs.srv import Trigger

        cli = self.node.create_client(Trigger, c.START_SERVICE)
        if not cli.wait_for_service(timeout_sec=timeout):
            raise LaunchError(f"{cli.srv_name} not available", EXIT_NO_GRAPH)
        res = self._call(cli, Trigger.Request(), timeout)
        if not res.success:
            raise LaunchError(f"plant refused to start: {res.message}", EXIT_CONFIG)

    def _call(self, cli: Any, req: Any, timeout: float) -> Any:
        fut = cli.call_async(req)
        deadline = time.monotonic() + timeout
        while not fut.done():
            if time.monotonic() > deadline:
                raise LaunchError(f"no answer from {cli.srv_name}", EXIT_NO_GRAPH)
            self.executor.spin_once(timeout_sec=0.05)
        return fut.result()

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


_LISTENING = re.compile(r"foxglove: (ws://\S+)")  # what LiveView logs once it listens


def foxglove_url_in(log: Path) -> str | None:
    """The live view's URL from the log of the node that serves it, once it listens."""
    found = _LISTENING.search(log.read_text(errors="replace")) if log.exists() else None
    return found.group(1) if found else None


_LOG_ERROR = re.compile(r"\[(FATAL|ERROR)\]|Error\b|Exception\b|error:")


def last_error(log: Path) -> str:
    """The last line of a node's log that reports an error ("" if none), for the message that
    says the node died: the reason is there, and the user should not have to look for it.
    """
    try:
        lines = [ln.strip() for ln in log.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return next((line for line in reversed(lines) if _LOG_ERROR.search(line)), "")


def death_note(graph: Graph, name: str) -> str:
    """``; its log says: LINE (DIR/logs/NAME.log)`` for a node that died."""
    log = graph.out / "logs" / f"{name}.log"
    line = last_error(log)
    return f"; its log says: {line} (see {log})" if line else f"; no error in its log ({log})"


def _check_alive(graph: Graph) -> None:
    for name, p in graph.watched.items():
        if p.poll() is not None:
            raise LaunchError(
                f"node '{name}' died (exit code {p.returncode}){death_note(graph, name)}",
                EXIT_NODE_DIED,
            )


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
        LaunchError: a node died (after the fail-safe timeout, so it shows in the record) or
            the simulated time stopped advancing for :data:`STALL_S`.

    """
    rec = sup.rec
    dead: str | None = None
    grace_end = 0.0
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
                    grace_end = time.monotonic() + failsafe_timeout + 1.0
                    break
        elif time.monotonic() > grace_end:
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


# --- collection ---------------------------------------------------------------------------


@dataclass
class SilResult:
    """What a SIL run produced."""

    code: int
    message: str
    metrics: dict[str, Any] | None
    series: dict[str, np.ndarray] | None


def collect(
    out: Path,
    code: int,
    message: str,
    exits: dict[str, int | None] | None = None,
    wall_time_s: float = 0.0,
    events: Sequence[dict[str, Any]] = (),
) -> SilResult:
    """The run's metrics and time series from its bag (written into ``out``). What the bag
    cannot hold when the recorder died first (the launcher's ``run_end``: exit codes, wall
    time) comes from the launcher itself.

    A run that ended "well" (``code`` 0) but whose record could not be built, or in which the
    actuator channel answered samples with its fail-safe although the controller sent no
    command for them, gets :data:`EXIT_BAD_RECORD` and the reason in ``message``; its
    ``metrics.json`` then holds what the bag could count.
    """
    metrics, series = None, None
    notes = [message] if message else []
    try:
        run = analyze_bag(out / "bag")
        metrics, series = run.metrics, run.series
        if metrics is None:
            metrics = {**run.info, **run.counts, "record_complete": False}
        if "exit_code" not in metrics:
            metrics["exit_code"], metrics["node_exit_codes"] = code, exits or {}
            if not metrics.get("wall_time_s") and wall_time_s > 0.0:
                metrics["wall_time_s"] = wall_time_s
                if "simulated_s" in metrics:
                    metrics["real_time_factor"] = metrics["simulated_s"] / wall_time_s
        lost = metrics.get("samples_published", 0) - metrics.get("samples_recorded_complete", 0)
        if series is not None and lost > 0:
            notes.append(f"the bag misses {lost} samples")
        if run.truncated:
            notes.append(f"bag truncated: {run.note}")
        problem = record_problem(run, events)
        if problem and code == EXIT_OK:
            code = EXIT_BAD_RECORD
            notes.append(problem)
    except (FileNotFoundError, ValueError) as exc:
        notes.append(f"no usable bag: {exc}")
        code = code or EXIT_NODE_DIED
        # what the launcher itself knows, so the run still says how it ended and why
        metrics = {
            "exit_code": code,
            "node_exit_codes": exits or {},
            "wall_time_s": wall_time_s,
            "record_complete": False,
            "record_problem": f"no usable bag: {exc}",
        }
    if metrics is not None:
        if code != metrics.get("exit_code"):
            metrics["exit_code"] = code
        write_json(out / "metrics.json", metrics)
    if series is not None:
        save_series(out / "timeseries.npz", series)
    return SilResult(code, "; ".join(notes), metrics, series)


def record_problem(run: BagRun, events: Sequence[dict[str, Any]]) -> str:
    """Why a finished run's record is not what the configured controller did ('' when it is):
    no complete sample, or samples answered by the fail-safe without a command; with the
    foreign publishers the nodes dropped, which explain both.
    """
    counts = run.counts
    answered = counts.get("failsafe_without_command", 0)
    diverged = run.metrics is not None and run.metrics.get("diverged_at_s") is not None
    if (run.series is not None and not answered) or diverged:
        return ""
    mu = c.resolve(c.MU.name, run.namespace)
    commands = counts["recorded_messages"].get(mu, 0)
    if commands == 0 and counts["recorded_messages"].get(mu + c.FOREIGN, 0):
        head = f"no command reached the plant: every {mu} sample was foreign to the graph"
    elif commands == 0:
        head = "the controller computed no command"
    else:
        head = f"the fail-safe answered {answered} samples for which the controller sent no command"
    causes = []
    for e in events:
        if e.get("kind") == "foreign_publisher":
            node = str(e.get("reported_by", "?")).rsplit("/", 1)[-1]
            causes.append(
                f"{node} dropped the samples of {e.get('node')} on {e.get('topic')} "
                f"as foreign (see logs/{node}.log)"
            )
    if not causes:
        causes = [
            "no node reported a foreign publisher (see logs/controller.log and "
            "logs/actuator_channel.log)"
        ]
    if run.series is None:
        head += " (no sample has every topic: no timeseries.npz)"
    return f"{head}: " + "; ".join(causes)


def parse_endpoint(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` (``--foxglove``) to ``(host, port)``; the host defaults to 127.0.0.1.

    Raises:
        ScenarioError: for a malformed value.

    """
    host, sep, port = text.rpartition(":")
    host = host if sep else "127.0.0.1"
    try:
        number = int(port)
    except ValueError:
        raise ScenarioError(f"--foxglove expects [HOST:]PORT, got {text!r}") from None
    if not 0 <= number <= 65535 or not host:
        raise ScenarioError(f"--foxglove expects [HOST:]PORT with PORT in 0..65535, got {text!r}")
    return host, number


def check_free_port(host: str, port: int) -> None:
    """Refuse a busy port (or an address this machine does not have) before anything starts."""
    import socket

    if port == 0:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind((host, port))
        except OSError as exc:
            raise ScenarioError(
                f"--foxglove {host}:{port}: cannot listen there ({exc.strerror})"
            ) from None


def run_info(scenario: Scenario, mode: str, namespace: str) -> dict[str, Any]:
    """The run facts the bag carries (``run_info``), for ``auv-ftc analyze``."""
    cp = scenario.params("controller")
    return {
        "scenario": scenario.name,
        "controller": str(cp.get("type")),
        "variant": str(cp.get("variant")),
        "duration_s": scenario.duration,
        "control_period_s": scenario.control_period,
        "fault_time_s": fault_time(scenario.params("actuator_channel")),
        "l": scenario.hand_offset,
        "plant_dt_s": float(scenario.params("plant").get("dt")),
        "mode": mode,
        "source": "auv-ftc sil",
        "namespace": c.normalize_namespace(namespace),
    }


def run_sil(
    scenario: Scenario,
    out: Path,
    mode: str = "lockstep",
    graph_timeout: float = 60.0,
    progress: Callable[[float], None] | None = None,
    commands: dict[str, list[str]] | None = None,
    domain_id: int | None = None,
    namespace: str = "",
    foxglove: tuple[str, int] | None = None,
) -> SilResult:
    """Run ``scenario`` over the node graph and write the run's files into ``out``.

    ``commands`` replaces a node's executable (``{"controller": ["/path/to/my_controller"]}``):
    your own node, or an installed one, runs against the others. It gets the same
    ``--ros-args ... --params-file ...`` arguments and must keep the contract. ``domain_id``
    defaults to :func:`pick_domain_id`; ``namespace`` puts the whole graph (nodes, topics,
    clock) under ``/NAMESPACE``, so several graphs can share a domain.
    """
    unknown = set(commands or {}) - set(NODE_MODULES)
    if unknown:
        raise ScenarioError(
            f"--exec: unknown node(s) {sorted(unknown)}; expected {list(NODE_MODULES)}"
        )
    try:
        namespace = c.normalize_namespace(namespace)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    if (out / "bag").exists():
        raise ScenarioError(f"{out / 'bag'} exists already; choose a new --out")
    if foxglove is not None:
        check_free_port(*foxglove)
    node_scn, inject = prepare(scenario, mode)
    out.mkdir(parents=True, exist_ok=True)
    params_file = out / "params.yaml"
    params_file.write_text(node_scn.to_yaml(namespace))
    domain = pick_domain_id() if domain_id is None else domain_id
    sources = node_scn.params("actuator_channel").get("security.mu_sources")
    graph = Graph(
        out, params_file, child_environment(domain), namespace, commands, sources, foxglove
    )
    graph.start()
    rec = Recording()
    sup = None
    code, message = EXIT_OK, ""
    wall0 = time.monotonic()
    stop: dict[str, Any] = {"signal": None}

    def on_signal(signum: int, frame: Any) -> None:
        stop["signal"] = signum

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        sup = Supervisor(rec, domain, namespace)
        sup.wait_for_graph(graph_timeout, graph, stop)
        sup.wait_for_nodes(graph_timeout, graph.pinned, stop)
        if foxglove is not None:
            print(f"foxglove: {graph.foxglove_url()}", file=sys.stderr, flush=True)
        sup.publish_run(RUN_INFO, run_info(scenario, mode, namespace))
        if inject:
            sup.set_parameters("actuator_channel", inject)
        rec.event("start", domain_id=domain, namespace=namespace)
        wall0 = time.monotonic()
        sup.start_plant()
        timeout = float(node_scn.params("actuator_channel").get("failsafe.timeout"))
        supervise(sup, graph, stop, timeout, progress)
    except KeyboardInterrupt:
        code, message = EXIT_INTERRUPTED, "interrupted"
    except LaunchError as exc:
        code, message = exc.code, str(exc)
    except Exception as exc:  # never leave the node processes behind
        import traceback

        (out / "logs" / "launcher.log").write_text(traceback.format_exc())
        code, message = (
            EXIT_INTERNAL,
            f"internal error {exc!r} (traceback in {out / 'logs' / 'launcher.log'})",
        )
    wall = time.monotonic() - wall0
    exits = graph.stop_nodes()
    if sup is not None:
        sup.publish_run(
            RUN_END,
            {
                "wall_time_s": wall,
                "exit_code": code,
                "node_exit_codes": exits,
                "ros_domain_id": domain,
            },
        )
        sup.close()
    rec_exit = graph.stop()[c.RECORDER]
    for s, handler in previous.items():
        signal.signal(s, handler)
    rec.event("stopped", exit_codes={**exits, c.RECORDER: rec_exit})
    write_json(out / "events.json", rec.events)
    (out / "scenario.yaml").write_text(scenario.to_yaml())
    return collect(out, code, message, exits, wall, rec.events)
