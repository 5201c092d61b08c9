"""``auv-ftc sil``: bring up the four nodes as separate OS processes, run a scenario over DDS, and
collect what crossed the graph into the same ``metrics.json`` / ``timeseries.npz`` as
``auv-ftc sim``.

Bring-up: write ``DIR/params.yaml`` (the scenario with the run's choices), pick a
``ROS_DOMAIN_ID`` (unless the caller set one), start ``plant``, ``reference``,
``actuator_channel`` and ``controller`` (logs in ``DIR/logs/``), wait until every topic of the
contract has its publisher and subscribers, inject the scenario's faults through the actuator
channel's ``fault.*`` parameters (so they appear on ``/parameter_events``), then call
``/plant/start``. A fifth process, the ``recorder`` node, writes every topic into ``DIR/bag``
(rosbag2, MCAP); when the run is over the launcher reads that bag through the same code as
``auv-ftc analyze``, so the live ``metrics.json`` and the bag's agree by construction.

It ends when the plant reports ``finished`` or ``diverged`` (exit 0), on Ctrl-C (130), or when a
node dies (3, naming it; the run goes on for the actuator channel's fail-safe timeout first, so
the fail-safe shows in the record). Wall-clock stamps here are for the launcher's event log
only; no control code reads them.
"""

from __future__ import annotations

import json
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

from auv_ftc_ros.analysis.bag_run import RUN_END, RUN_INFO, analyze_bag, run_diagnostic
from auv_ftc_ros.offline import build_all, write_json
from auv_ftc_ros.scenario import (
    FAULT_FIELDS,
    Scenario,
    ScenarioError,
    build_trajectory,
    fault_spec,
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
RECORDER_MODULE = "auv_ftc_ros.nodes.recorder"
STALL_S = 30.0  # wall seconds without simulated progress before the run is declared stalled
EXIT_OK, EXIT_CONFIG, EXIT_NODE_DIED, EXIT_NO_GRAPH, EXIT_INTERNAL = 0, 2, 3, 4, 5
EXIT_INTERRUPTED = 130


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
    sets = [f"plant.mode={mode}"]
    cp = scenario.params("controller")
    if not cp.values.get("ref_speed"):
        traj = build_trajectory(scenario.params("reference"))
        sets.append(f"controller.ref_speed={max(traj.max_speed, 1e-6)!r}")
    ap = scenario.params("actuator_channel")
    enabled = [ch for ch in ("u", "r") if ap.values.get(f"fault.{ch}.enabled")]
    sets += [f"actuator_channel.fault.{ch}.enabled=false" for ch in enabled]
    inject = {}
    for ch in enabled:  # the full spec (defaults filled, ROS types: 40 -> 40.0)
        spec = fault_spec(ap, ch)
        inject.update({f"fault.{ch}.{name}": getattr(spec, name) for name in FAULT_FIELDS})
    node_scn = scenario.with_overrides(sets)
    node_scn.sections.setdefault("/**", {})["use_sim_time"] = True  # every node on /clock
    return node_scn, inject


@dataclass
class Recording:
    """The launcher's view of the run: plant state, simulated time reached, event log."""

    events: list[dict[str, Any]] = field(default_factory=list)
    plant_status: str = "waiting"
    plant_summary: dict[str, str] = field(default_factory=dict)
    sim_time: float = 0.0
    recorder_ready: bool = False

    def event(self, kind: str, **info: Any) -> None:
        """Log an event with the wall-clock time of its receipt (launcher only)."""
        self.events.append({"kind": kind, "wall_time": time.time(), **info})


def _spawn(
    name: str, params: Path, logs: Path, env: dict[str, str], command: list[str] | None
) -> subprocess.Popen[bytes]:
    log = (logs / f"{name}.log").open("wb")
    exe = command or [sys.executable, "-m", NODE_MODULES[name]]
    cmd = [*exe, "--ros-args", "--params-file", str(params), "-r", f"__node:={name}"]
    return subprocess.Popen(
        cmd, stdout=log, stderr=subprocess.STDOUT, env=env, preexec_fn=_die_with_parent
    )


def _die_with_parent() -> None:
    """In the child: get SIGTERM when the launcher dies, even by SIGKILL (Linux), so no node
    outlives it.
    """
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class Supervisor:
    """The launcher's own rclpy node: waits for the graph, injects faults, starts the plant,
    watches ``/diagnostics`` and puts the run facts on it for the recorder.
    """

    def __init__(self, rec: Recording) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        # the launcher handles SIGINT itself (a flag), so cleanup is never cut short
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("sil_supervisor", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.rec = rec
        self.node.create_subscription(
            c.DIAGNOSTICS.msg_type, c.DIAGNOSTICS.name, self._on_diag, c.DIAGNOSTICS.qos
        )
        self.pub_diag = self.node.create_publisher(
            c.DIAGNOSTICS.msg_type, c.DIAGNOSTICS.name, c.DIAGNOSTICS.qos
        )

    def publish_run(self, message: str, values: dict[str, Any]) -> None:
        """Run facts on ``/diagnostics``, for the bag (``run_info`` / ``run_end``)."""
        self.pub_diag.publish(run_diagnostic(message, values))
        self.spin(0.3)  # let the recorder have it

    def _on_diag(self, msg: Any) -> None:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            if st.name == "/plant" and "t" in values:
                self.rec.sim_time = float(values["t"])  # progress, from the plant's 1 Hz report
            if st.name == "/plant" and st.message == "finished":
                self.rec.plant_status = "finished"
                self.rec.plant_summary = {"message": st.message, **values}
            elif st.message.startswith("diverged"):  # the plant's or the controller's
                self.rec.plant_status = "diverged"
                self.rec.plant_summary = {"message": f"{st.name}: {st.message}", **values}
            if st.name == "/recorder" and st.message == "ready":
                self.rec.recorder_ready = True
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
                wanted = len(t.subscribers) + 1  # + the recorder
                if t is c.DIAGNOSTICS:
                    wanted = 2  # the recorder and this supervisor
                if t is not c.CLOCK and self.node.count_subscribers(t.name) < wanted:
                    who = ", ".join((*t.subscribers, "recorder"))
                    missing.append(f"{t.name} lacks subscribers ({who})")
            names = set(self.node.get_node_names())
            missing += [
                f"node /{n} not discovered" for n in (*c.NODES, "recorder") if n not in names
            ]
            if not missing:
                return
            self.spin(0.1)
        raise LaunchError(
            "graph not connected after {:.0f} s: {}".format(timeout, "; ".join(missing)),
            EXIT_NO_GRAPH,
        )

    def wait_for_recorder(self, timeout: float, stop: dict[str, Any]) -> None:
        """Until the recorder has matched a publisher on every per-sample topic, then half a
        second for the writers' side of the matching.
        """
        deadline = time.monotonic() + timeout
        while not self.rec.recorder_ready:
            if stop["signal"] is not None:
                raise KeyboardInterrupt
            if time.monotonic() > deadline:
                raise LaunchError("the recorder did not match every topic in time", EXIT_NO_GRAPH)
            self.spin(0.1)
        self.spin(0.5)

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
    unknown = set(commands or {}) - set(NODE_MODULES)
    if unknown:
        raise ScenarioError(
            f"--exec: unknown node(s) {sorted(unknown)}; expected {list(NODE_MODULES)}"
        )
    out.mkdir(parents=True, exist_ok=True)
    logs = out / "logs"
    logs.mkdir(exist_ok=True)
    bag = out / "bag"
    if bag.exists():
        raise ScenarioError(f"{bag} exists already; choose a new --out")
    node_scn, inject = prepare(scenario, mode)
    params_file = out / "params.yaml"
    params_file.write_text(node_scn.to_yaml())
    domain = pick_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rec = Recording()
    recorder = subprocess.Popen(
        [sys.executable, "-m", RECORDER_MODULE, "--ros-args", "-p", f"output:={bag}"],
        stdout=(logs / "recorder.log").open("wb"), stderr=subprocess.STDOUT, env=env,
        preexec_fn=_die_with_parent,
    )  # fmt: skip
    procs: dict[str, subprocess.Popen[bytes]] = {}
    for name in NODE_MODULES:
        try:
            procs[name] = _spawn(name, params_file, logs, env, (commands or {}).get(name))
        except OSError as exc:  # e.g. an --exec command that does not exist
            _stop({**procs, "recorder": recorder})
            raise ScenarioError(f"cannot start node '{name}': {exc}") from None
    pids = {n: p.pid for n, p in procs.items()} | {"recorder": recorder.pid, "domain_id": domain}
    (out / "pids.json").write_text(json.dumps(pids))
    watched = {**procs, "recorder": recorder}
    sup = None
    code, message = EXIT_OK, ""
    wall0 = time.monotonic()
    stop: dict[str, Any] = {"signal": None}

    def on_signal(signum: int, frame: Any) -> None:
        stop["signal"] = signum

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    cp = scenario.params("controller")
    info = {
        "scenario": scenario.name,
        "controller": str(cp.values.get("type", "fxtnn")),
        "variant": str(cp.values.get("variant", "practical")),
        "duration_s": scenario.duration,
        "control_period_s": scenario.control_period,
        "fault_time_s": fault_time(scenario.params("actuator_channel")),
        "l": hand_offset(cp),
        "plant_dt_s": float(scenario.params("plant").values.get("dt", 0.001)),
        "mode": mode,
        "source": "auv-ftc sil",
    }
    try:
        sup = Supervisor(rec)
        sup.wait_for_graph(graph_timeout, watched, stop)
        sup.wait_for_recorder(graph_timeout, stop)
        sup.publish_run(RUN_INFO, info)
        if inject:
            sup.set_parameters("actuator_channel", inject)
        rec.event("start", domain_id=domain)
        wall0 = time.monotonic()
        sup.start_plant()
        dead: str | None = None
        grace_end = 0.0
        progress_at, last_t = time.monotonic(), -1.0
        while rec.plant_status in ("waiting", "running"):
            sup.spin(0.1)
            if stop["signal"] is not None:
                raise KeyboardInterrupt
            if progress is not None:
                progress(rec.sim_time)
            if rec.sim_time > last_t:
                progress_at, last_t = time.monotonic(), rec.sim_time
            elif time.monotonic() - progress_at > STALL_S:
                raise LaunchError(
                    f"no progress for {STALL_S:.0f} s at t={rec.sim_time:.2f} s "
                    "(see the nodes' logs)",
                    EXIT_NO_GRAPH,
                )
            if dead is None:
                for name, p in watched.items():
                    if p.poll() is not None:
                        dead = name
                        rec.event("node_died", node=name, exit_code=p.returncode)
                        timeout = float(
                            node_scn.params("actuator_channel").values.get("failsafe.timeout", 0.5)
                        )
                        grace_end = time.monotonic() + timeout + 1.0
                        break
            elif time.monotonic() > grace_end:
                rc = watched[dead].returncode
                how = (
                    f"signal {signal.Signals(-rc).name}"
                    if rc is not None and rc < 0
                    else f"exit code {rc}"
                )
                raise LaunchError(
                    f"node '{dead}' died ({how}) at t={rec.sim_time:.2f} s", EXIT_NODE_DIED
                )
    except KeyboardInterrupt:
        code, message = EXIT_INTERRUPTED, "interrupted"
    except LaunchError as exc:
        code, message = exc.code, str(exc)
    except Exception as exc:  # never leave the node processes behind
        import traceback

        (logs / "launcher.log").write_text(traceback.format_exc())
        code, message = (
            EXIT_INTERNAL,
            f"internal error {exc!r} (traceback in {logs / 'launcher.log'})",
        )
    wall = time.monotonic() - wall0
    exits = _stop(procs)
    if sup is not None:
        sup.publish_run(RUN_END, {"wall_time_s": wall, "exit_code": code, "node_exit_codes": exits,
                                  "ros_domain_id": domain})  # fmt: skip
        sup.close()
    rec_exit = _stop({"recorder": recorder}, timeout=20.0)["recorder"]
    for s, handler in previous.items():
        signal.signal(s, handler)
    rec.event("stopped", exit_codes={**exits, "recorder": rec_exit})
    write_json(out / "events.json", rec.events)
    (out / "scenario.yaml").write_text(scenario.to_yaml())
    metrics, series = None, None
    try:
        run = analyze_bag(bag)
        metrics, series = run.metrics, run.series
        if metrics and metrics.get("samples_recorded_complete", 0) < metrics.get(
            "samples_published", 0
        ):
            lost = metrics["samples_published"] - metrics["samples_recorded_complete"]
            message = (message + "; " if message else "") + f"the bag misses {lost} samples"
        if run.truncated:
            message = (message + "; " if message else "") + f"bag truncated: {run.note}"
    except (FileNotFoundError, ValueError) as exc:
        message = (message + "; " if message else "") + f"no usable bag: {exc}"
        code = code or EXIT_NODE_DIED
    if metrics is not None and series is not None:
        write_json(out / "metrics.json", metrics)
        np.savez_compressed(out / "timeseries.npz", **series)
    return SilResult(code, message, metrics, series)


def main_sil(args: Any) -> int:
    """The ``auv-ftc sil`` command (argparse namespace from the CLI)."""
    from auv_ftc_ros.analysis.figures import write_figures
    from auv_ftc_ros.cli import Progress
    from auv_ftc_ros.offline import configure, run_baseline, summary_line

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
        cmp_run = run_baseline(args.scenario, args.duration, args.overrides, out)
        runs.append((cmp_run.label + " (offline)", cmp_run.result.series))
        print(summary_line(cmp_run.metrics))
    if runs and not args.no_figures:
        fault = res.metrics.get("fault_time_s") if res.metrics else None
        write_figures(runs, out / "figures", fault if isinstance(fault, float) else None)
    if res.code != EXIT_OK:
        print(f"auv-ftc sil: {res.message}", file=sys.stderr)
    return res.code
