"""``auv-ftc sil``: bring up the four nodes as separate OS processes, run a scenario over DDS, and
collect what crossed the graph into the same ``metrics.json`` / ``timeseries.npz`` as
``auv-ftc sim``.

Bring-up: write ``DIR/params.yaml`` (the scenario with the run's choices), pick a
``ROS_DOMAIN_ID`` (unless the caller set one), start ``plant``, ``reference``,
``actuator_channel`` and ``controller`` (logs in ``DIR/logs/``), wait until every topic of the
contract has its publisher and subscribers, inject the scenario's faults through the actuator
channel's ``fault.*`` parameters (so they appear on ``/parameter_events``), then call
``/plant/start``. A supervisor node records every data topic raw (CDR bytes; decoding waits until
the run is over, to stay off the critical path).

It ends when the plant reports ``finished`` or ``diverged`` (exit 0), on Ctrl-C (130), or when a
node dies (3, naming it; the run goes on for the actuator channel's fail-safe timeout first, so
the fail-safe shows in the record). Wall-clock stamps here are for the launcher's event log
only; no control code reads them.
"""

from __future__ import annotations

import json
import math
import os
import random
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from auv_ftc_ros.offline import assemble_metrics, build_all, write_json
from auv_ftc_ros.scenario import (
    Scenario,
    ScenarioError,
    build_trajectory,
    fault_time,
    hand_offset,
)
from auv_msgs_py import contract as c

NODE_MODULES = {
    "plant": "auv_plant_sim.plant_node",
    "reference": "auv_ftc_ros.nodes.reference",
    "actuator_channel": "auv_ftc_ros.nodes.actuator_channel",
    "controller": "auv_ftc_ros.nodes.controller",
}
RECORDED = (c.ODOMETRY, c.DISTURBANCE, c.REFERENCE, c.MU, c.INTERNALS, c.TAU, c.QUANTIZED,
            c.DEAD_ZONE, c.FAULT_TRUTH)  # fmt: skip
EXIT_OK, EXIT_CONFIG, EXIT_NODE_DIED, EXIT_NO_GRAPH, EXIT_INTERRUPTED = 0, 2, 3, 4, 130


class LaunchError(RuntimeError):
    """The graph could not be brought up or run; the message says why."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


def pick_domain_id() -> int:
    """``ROS_DOMAIN_ID`` from the environment, else a random one in 100..199 (0 is other users')."""
    env = os.environ.get("ROS_DOMAIN_ID")
    return int(env) if env else random.randint(100, 199)


def prepare(scenario: Scenario, mode: str) -> tuple[Scenario, dict[str, Any]]:
    """The node-side scenario and the fault parameters to inject once the graph is up.

    Scheduled faults are switched off in the file and set through the parameter service instead
    (with their start times, so they act at exactly the scheduled sample). The controller's
    ``ref_speed`` is filled from the reference when the file does not give it.
    """
    sets = [f"plant.mode={mode}", "scenario.use_sim_time=true"]
    cp = scenario.params("controller")
    if not cp.values.get("ref_speed"):
        traj = build_trajectory(scenario.params("reference"))
        sets.append(f"controller.ref_speed={max(traj.max_speed, 1e-6)!r}")
    ap = scenario.params("actuator_channel")
    inject = {k: v for k, v in ap.values.items() if k.startswith("fault.")}
    for ch in ("u", "r"):
        if ap.values.get(f"fault.{ch}.enabled"):
            sets.append(f"actuator_channel.fault.{ch}.enabled=false")
    node_scn = scenario.with_overrides(sets)
    # use_sim_time is a plain parameter name, not scenario.*: move it
    shared = node_scn.sections.setdefault("/**", {})
    shared["use_sim_time"] = shared.pop("scenario.use_sim_time")
    return node_scn, {
        k: v for k, v in inject.items() if ap.values.get(f"fault.{k.split('.')[1]}.enabled")
    }


@dataclass
class Recording:
    """Raw messages by topic, and the launcher's event log."""

    raw: dict[str, list[bytes]] = field(default_factory=lambda: {t.name: [] for t in RECORDED})
    events: list[dict[str, Any]] = field(default_factory=list)
    plant_status: str = "waiting"
    plant_summary: dict[str, str] = field(default_factory=dict)
    samples: int = 0

    def event(self, kind: str, **info: Any) -> None:
        """Log an event with the wall-clock time of its receipt (launcher only)."""
        self.events.append({"kind": kind, "wall_time": time.time(), **info})


def _spawn(
    name: str, params: Path, logs: Path, env: dict[str, str], command: list[str] | None
) -> subprocess.Popen[bytes]:
    log = (logs / f"{name}.log").open("wb")
    exe = command or [sys.executable, "-m", NODE_MODULES[name]]
    cmd = [*exe, "--ros-args", "--params-file", str(params), "-r", f"__node:={name}"]
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)


class Supervisor:
    """The launcher's own rclpy node: waits for the graph, injects, starts, records."""

    def __init__(self, rec: Recording) -> None:
        import rclpy
        from rclpy.experimental import EventsExecutor

        self.rclpy = rclpy
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        # the launcher handles SIGINT itself (a flag), so cleanup is never cut short
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("sil_supervisor", context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.rec = rec
        for topic in RECORDED:
            self.node.create_subscription(
                topic.msg_type, topic.name, self._raw_cb(topic.name), topic.qos, raw=True
            )
        self.node.create_subscription(
            c.DIAGNOSTICS.msg_type, c.DIAGNOSTICS.name, self._on_diag, c.DIAGNOSTICS.qos
        )

    def _raw_cb(self, name: str) -> Any:
        store = self.rec.raw[name]
        if name == c.ODOMETRY.name:

            def cb(data: bytes) -> None:
                store.append(data)
                self.rec.samples += 1

            return cb
        return store.append

    def _on_diag(self, msg: Any) -> None:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            if st.name == "/plant" and st.message == "finished":
                self.rec.plant_status = "finished"
                self.rec.plant_summary = {"message": st.message, **values}
            elif st.message.startswith("diverged"):  # the plant's or the controller's
                self.rec.plant_status = "diverged"
                self.rec.plant_summary = {"message": f"{st.name}: {st.message}", **values}
            if st.name == "/actuator_channel" and st.message.startswith("fail-safe"):
                self.rec.event("failsafe", node=st.name, message=st.message, **values)

    def spin(self, seconds_: float) -> None:
        """Process callbacks for about ``seconds_``."""
        end = time.monotonic() + seconds_
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def wait_for_graph(
        self, timeout: float, procs: dict[str, subprocess.Popen[bytes]], stop: dict[str, Any]
    ) -> None:
        """Until every contract topic has its publisher and subscribers (and the start service)."""
        deadline = time.monotonic() + timeout
        missing: list[str] = []
        while time.monotonic() < deadline:
            if stop["signal"] is not None:
                raise KeyboardInterrupt
            _check_alive(procs)
            missing = []
            for t in c.TOPICS:
                if t.publisher in c.NODES and self.node.count_publishers(t.name) < 1:
                    missing.append(f"{t.name} has no publisher ({t.publisher})")
                mine = 1 if t in RECORDED else 0
                if (
                    self.node.count_subscribers(t.name) < len(t.subscribers) + mine
                    and t.name != c.CLOCK.name
                ):
                    missing.append(f"{t.name} lacks subscribers ({', '.join(t.subscribers)})")
            names = set(self.node.get_node_names())
            missing += [f"node /{n} not discovered" for n in c.NODES if n not in names]
            if not missing:
                return
            self.spin(0.1)
        raise LaunchError(
            "graph not connected after {:.0f} s: {}".format(timeout, "; ".join(missing)),
            EXIT_NO_GRAPH,
        )

    def set_parameters(self, node: str, params: dict[str, Any], timeout: float = 10.0) -> None:
        """Set parameters on ``node`` atomically through its standard service."""
        from rcl_interfaces.srv import SetParametersAtomically
        from rclpy.parameter import Parameter

        cli = self.node.create_client(SetParametersAtomically, f"/{node}/set_parameters_atomically")
        if not cli.wait_for_service(timeout_sec=timeout):
            raise LaunchError(f"/{node} offers no parameter service", EXIT_NO_GRAPH)
        req = SetParametersAtomically.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in params.items()]
        )
        res = self._call(cli, req, timeout)
        if not res.result.successful:
            raise LaunchError(f"/{node} refused {sorted(params)}: {res.result.reason}", EXIT_CONFIG)

    def start_plant(self, timeout: float = 10.0) -> None:
        """Call ``/plant/start``."""
        from std_srvs.srv import Trigger

        cli = self.node.create_client(Trigger, c.START_SERVICE)
        if not cli.wait_for_service(timeout_sec=timeout):
            raise LaunchError(f"{c.START_SERVICE} not available", EXIT_NO_GRAPH)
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


def _check_alive(procs: dict[str, subprocess.Popen[bytes]]) -> None:
    for name, p in procs.items():
        if p.poll() is not None:
            raise LaunchError(f"node '{name}' died (exit code {p.returncode})", EXIT_NODE_DIED)


def _stop(procs: dict[str, subprocess.Popen[bytes]], timeout: float = 5.0) -> dict[str, int | None]:
    """SIGINT every child, then SIGKILL what is left; exit codes by node."""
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


@dataclass
class SilResult:
    """What a SIL run produced."""

    code: int
    message: str
    metrics: dict[str, Any] | None
    series: dict[str, np.ndarray] | None


def run_sil(
    scenario: Scenario,
    out: Path,
    mode: str = "lockstep",
    graph_timeout: float = 60.0,
    progress: Any = None,
    commands: dict[str, list[str]] | None = None,
) -> SilResult:
    """Run ``scenario`` over the node graph and write the run's files into ``out``.

    ``commands`` replaces a node's executable (``{"controller": ["/path/to/my_controller"]}``):
    your own node, or an installed one, runs against the others. It gets the same
    ``--ros-args --params-file ... -r __node:=NAME`` arguments and must keep the contract.
    """
    out.mkdir(parents=True, exist_ok=True)
    logs = out / "logs"
    logs.mkdir(exist_ok=True)
    node_scn, inject = prepare(scenario, mode)
    params_file = out / "params.yaml"
    params_file.write_text(node_scn.to_yaml())
    domain = pick_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rec = Recording()
    unknown = set(commands or {}) - set(NODE_MODULES)
    if unknown:
        raise ScenarioError(
            f"--exec: unknown node(s) {sorted(unknown)}; expected {list(NODE_MODULES)}"
        )
    procs = {
        name: _spawn(name, params_file, logs, env, (commands or {}).get(name))
        for name in NODE_MODULES
    }
    (out / "pids.json").write_text(
        json.dumps({n: p.pid for n, p in procs.items()} | {"domain_id": domain})
    )
    sup = None
    code, message = EXIT_OK, ""
    wall0 = time.monotonic()
    stop = {"signal": None}

    def on_signal(signum: int, frame: Any) -> None:
        stop["signal"] = signum

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        sup = Supervisor(rec)
        sup.wait_for_graph(graph_timeout, procs, stop)
        if inject:
            sup.set_parameters("actuator_channel", inject)
        rec.event("start", domain_id=domain)
        wall0 = time.monotonic()
        sup.start_plant()
        dead: str | None = None
        grace_end = None
        while rec.plant_status == "waiting" or rec.plant_status == "running":
            sup.spin(0.1)
            if stop["signal"] is not None:
                raise KeyboardInterrupt
            if rec.plant_status in ("finished", "diverged"):
                break
            if progress is not None:
                progress(rec.samples * scenario.control_period)
            if dead is None:
                for name, p in procs.items():
                    if p.poll() is not None:
                        dead = name
                        rec.event("node_died", node=name, exit_code=p.returncode)
                        timeout = float(
                            node_scn.params("actuator_channel").values.get("failsafe.timeout", 0.5)
                        )
                        grace_end = time.monotonic() + timeout + 1.0
                        break
            elif grace_end is not None and time.monotonic() > grace_end:
                rc = procs[dead].returncode
                how = (
                    f"signal {signal.Signals(-rc).name}"
                    if rc is not None and rc < 0
                    else f"exit code {rc}"
                )
                raise LaunchError(
                    f"node '{dead}' died ({how}) "
                    f"at t={rec.samples * scenario.control_period:.2f} s",
                    EXIT_NODE_DIED,
                )
    except KeyboardInterrupt:
        code, message = EXIT_INTERRUPTED, "interrupted"
    except LaunchError as exc:
        code, message = exc.code, str(exc)
    wall = time.monotonic() - wall0
    if sup is not None:
        sup.close()
    exits = _stop(procs)
    for s, handler in previous.items():
        signal.signal(s, handler)
    rec.event("stopped", exit_codes=exits)
    write_json(out / "events.json", rec.events)
    series = collect_series(rec, hand_offset(scenario.params("controller")))
    metrics = None
    if series is not None:
        cp = scenario.params("controller")
        diverged = rec.plant_status == "diverged"
        metrics = assemble_metrics(
            series,
            scenario=scenario.name,
            controller=str(cp.values.get("type", "fxtnn")),
            variant=str(cp.values.get("variant", "practical")),
            duration_s=scenario.duration,
            control_period_s=scenario.control_period,
            fault_time=fault_time(scenario.params("actuator_channel")),
            switches=switches_from_series(series),
            diverged_at_s=float(rec.plant_summary.get("t", "nan")) if diverged else None,
            divergence_reason=rec.plant_summary.get("message") if diverged else None,
            wall_time_s=wall,
        )
        metrics.update(mode=mode, ros_domain_id=domain, exit_code=code, node_exit_codes=exits)
        for key in ("latency_median_ms", "latency_p99_ms", "latency_max_ms", "deadline_misses"):
            if key in rec.plant_summary:
                metrics[key] = float(rec.plant_summary[key])
        write_json(out / "metrics.json", metrics)
        np.savez_compressed(out / "timeseries.npz", **series)
    (out / "scenario.yaml").write_text(scenario.to_yaml())
    return SilResult(code, message, metrics, series)


def switches_from_series(series: dict[str, np.ndarray]) -> dict[str, int]:
    """Quantizer output changes per channel (the first sample counts when it is not 0)."""
    out = {}
    for ch in ("u", "r"):
        q = series[f"q_{ch}"]
        out[ch] = int(np.count_nonzero(np.diff(np.concatenate([[0.0], q]))))
    return out


def collect_series(rec: Recording, l: float) -> dict[str, np.ndarray] | None:
    """Decode the recording and align it by stamp into the offline time-series layout.

    A sample is kept when every per-sample topic has a message with its stamp (the last
    samples of an interrupted run may be incomplete).
    """
    from rclpy.serialization import deserialize_message

    from auv_msgs_py.cdr import unpack_odometry, unpack_reference, unpack_wrench
    from auv_msgs_py.convert import labelled_values

    def decode(topic: c.Topic, data: bytes) -> tuple[int, Any]:
        if topic in (c.FAULT_TRUTH, c.INTERNALS):  # labelled vectors carry their stamp
            vals = labelled_values(deserialize_message(data, topic.msg_type))
            return round(vals["stamp_s"] * 1e9), vals
        if topic is c.ODOMETRY:
            return unpack_odometry(data)
        if topic is c.REFERENCE:
            ns, pos, _, _ = unpack_reference(data)
            return ns, pos
        return unpack_wrench(data)

    by: dict[str, dict[int, Any]] = {}
    for topic in RECORDED:
        by[topic.name] = dict(decode(topic, data) for data in rec.raw[topic.name])
    needed = (c.ODOMETRY, c.REFERENCE, c.MU, c.TAU, c.QUANTIZED, c.DEAD_ZONE, c.FAULT_TRUTH,
              c.DISTURBANCE)  # fmt: skip
    stamps = sorted(set.intersection(*(set(by[t.name]) for t in needed)))
    if not stamps:
        return None
    cols: dict[str, list[float]] = {}

    def put(name: str, v: float) -> None:
        cols.setdefault(name, []).append(v)

    for ns in stamps:
        x, y, psi, u, v, r = by[c.ODOMETRY.name][ns]
        pos = by[c.REFERENCE.name][ns]
        for name, val in (("t", ns / 1e9), ("x", x), ("y", y), ("psi", psi), ("u", u), ("v", v),
                          ("r", r),
                          ("x1", x + l * math.cos(psi)), ("y1", y + l * math.sin(psi)),
                          ("x_d", pos[0]), ("y_d", pos[1])):  # fmt: skip
            put(name, val)
        for topic, prefix in (
            (c.MU, "mu"),
            (c.QUANTIZED, "q"),
            (c.DEAD_ZONE, "tau_f"),
            (c.TAU, "tau"),
        ):
            w = by[topic.name][ns]
            put(f"{prefix}_u", w[0])
            put(f"{prefix}_r", w[5])
        d = by[c.DISTURBANCE.name][ns]
        put("d_u", d[0])
        put("d_v", d[1])
        put("d_r", d[5])
        f = by[c.FAULT_TRUTH.name][ns]
        for k in ("gamma_u", "gamma_r", "chi_u", "chi_r"):
            put(k, f[k])
        internals = by[c.INTERNALS.name].get(ns)
        if internals is not None:
            for k in c.INTERNALS_FIELDS[1:]:
                put(k, internals[k])
    series = {k: np.asarray(v, dtype=float) for k, v in cols.items() if len(v) == len(stamps)}
    return series


def main_sil(args: Any) -> int:
    """The ``auv-ftc sil`` command (argparse namespace from the CLI)."""
    from auv_ftc_ros.analysis.figures import write_figures
    from auv_ftc_ros.cli import Progress
    from auv_ftc_ros.offline import configure, run_offline, summary_line, write_run

    try:
        scenario = configure(
            Scenario.load(args.scenario),
            args.controller,
            args.variant,
            args.duration,
            args.overrides,
        )
        build_all(scenario)  # a bad parameter is refused before any process starts
    except ScenarioError as exc:
        print(f"auv-ftc: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    out = Path(args.out)
    os.environ["ROS_DOMAIN_ID"] = str(pick_domain_id())
    print(
        f"auv-ftc sil: {scenario.name}, mode {args.mode}, "
        f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}",
        file=sys.stderr,
    )
    progress = Progress(f"sil {args.mode}", scenario.duration)
    commands = {}
    for item in args.exec:
        name, sep, cmd = item.partition("=")
        if not sep or not cmd.strip():
            print(f"auv-ftc: error: --exec expects NODE=COMMAND, got {item!r}", file=sys.stderr)
            return EXIT_CONFIG
        commands[name] = shlex.split(cmd)
    try:
        res = run_sil(scenario, out, args.mode, progress=progress, commands=commands)
    except ScenarioError as exc:
        print(f"auv-ftc: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    progress.done()
    if res.metrics is not None:
        print(summary_line(res.metrics))
    runs = []
    if res.series is not None:
        runs.append((f"{res.metrics['controller']}/{res.metrics['variant']} (SIL)", res.series))  # type: ignore[index]
    if args.compare and res.code == EXIT_OK:
        base = configure(
            Scenario.load(args.scenario), "baseline", None, args.duration, args.overrides
        )
        cmp_run = run_offline(base)
        write_run(cmp_run, out / "baseline")
        runs.append((cmp_run.label + " (offline)", cmp_run.result.series))
        print(summary_line(cmp_run.metrics))
    if runs and not args.no_figures:
        fault = res.metrics.get("fault_time_s") if res.metrics else None
        write_figures(runs, out / "figures", fault if isinstance(fault, float) else None)
    if res.code != EXIT_OK:
        print(f"auv-ftc sil: {res.message}", file=sys.stderr)
    return res.code
