"""Bring-up: the node graph as separate OS processes (``DIR/params.yaml``, one process per node and
the recorder, logs in ``DIR/logs/``, the environment each needs: own ``ROS_DOMAIN_ID``, discovery
on this host, optionally a namespace), and what their logs say when one dies.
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
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from auv_ftc_ros.apps.launcher.codes import EXIT_NO_GRAPH, EXIT_NODE_DIED, LaunchError
from auv_msgs_py import contract
from auv_msgs_py.params import ScenarioError
from auv_msgs_py.realtime import POLICIES
from auv_msgs_py.transport import loopback_environment

NODE_MODULES = {
    "plant": "auv_plant_sim.plant_node",
    "reference": "auv_ftc_ros.nodes.reference",
    "actuator_channel": "auv_ftc_ros.nodes.actuator_channel",
    "controller": "auv_ftc_ros.nodes.controller",
}
RECORDER_MODULE = "auv_ftc_ros.nodes.recorder"
DISCOVERY_RANGE = "LOCALHOST"  # no participant of a graph leaves this host


def discovery_range(external: Sequence[str] = ()) -> str:
    """How far the run's participants look for each other: this host only, unless some nodes
    run elsewhere (``--external``: other containers or machines), where the environment's
    ``ROS_AUTOMATIC_DISCOVERY_RANGE`` applies (ROS's default, ``SUBNET``, when unset; with
    ``ROS_STATIC_PEERS`` for a network without multicast).
    """
    if not external:
        return DISCOVERY_RANGE
    return os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "SUBNET"


def cpu_seconds(pids: Mapping[str, int]) -> dict[str, float]:
    """The CPU time (user and system, s) each named process has used so far, from
    ``/proc/PID/stat`` (Linux); a process that has gone, or a system without ``/proc``, is left
    out.
    """
    tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    used = {}
    for name, pid in pids.items():
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()  # after the command's name
        except OSError:
            continue
        used[name] = (int(fields[11]) + int(fields[12])) / tick  # utime, stime
    return used


def scheduling(pids: Mapping[str, int]) -> dict[str, dict[str, Any]]:
    """Each named process's scheduling policy, priority and whether its memory is locked, from
    the kernel (``sched_getscheduler``, ``/proc/PID/status``); a process that has gone is left
    out.
    """
    out: dict[str, dict[str, Any]] = {}
    for name, pid in pids.items():
        try:
            policy = os.sched_getscheduler(pid)
            priority = os.sched_getparam(pid).sched_priority
            status = Path(f"/proc/{pid}/status").read_text()
        except OSError:
            continue
        locked = any(
            line.startswith("VmLck:") and int(line.split()[1]) > 0 for line in status.splitlines()
        )
        out[name] = {
            "policy": POLICIES.get(policy, str(policy)),
            "priority": priority,
            "memory_locked": locked,
        }
    return out


def pick_domain_id() -> int:
    """``ROS_DOMAIN_ID`` from the environment, else a random one in 100..199 (0 is other users')."""
    env = os.environ.get("ROS_DOMAIN_ID")
    return int(env) if env else random.randint(100, 199)


def child_environment(domain_id: int, external: Sequence[str] = ()) -> dict[str, str]:
    """The environment of every process the launcher starts: this one's, on ``domain_id``,
    discovery as far as :func:`discovery_range` says; a local graph (LOCALHOST) on loopback UDP
    (:mod:`auv_msgs_py.transport`: a participant joining would stall shared memory).
    """
    reach = discovery_range(external)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE=reach)
    if reach == DISCOVERY_RANGE:
        env.update(loopback_environment(env))
    return env


# --- bring-up -----------------------------------------------------------------------------


def node_ros_args(name: str, namespace: str = "") -> list[str]:
    """``--ros-args`` of node ``name`` in a graph under ``namespace``: its name, namespace and
    clock (the launcher's and ``auv-ftc node``'s, so a node started either way is the same).
    """
    args = ["--ros-args", "-r", f"__node:={name}"]
    if namespace:
        args += ["-r", f"__ns:={namespace}", *contract.clock_remap(namespace)]
    return args


# The graph's own nodes read no ROS time (their timers run on the steady clock, their stamps are
# the samples'): without rclpy's time source they skip a /clock reader and a Python callback per
# sample each (lock-step +25-40 %, docs/performance.md). A node of yours (--exec, a launch file)
# keeps the params file's use_sim_time: true.
OWN_NODE_PARAMS = ("-p", "use_sim_time:=false")


def node_command(name: str, params_file: Path, namespace: str = "") -> list[str]:
    """The command line of node ``name`` of the graph, loading ``params_file``."""
    module = NODE_MODULES[name]
    return [
        sys.executable,
        "-m",
        module,
        *node_ros_args(name, namespace),
        "--params-file",
        str(params_file),
        *OWN_NODE_PARAMS,
    ]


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
        external: nodes this launcher does not start: they run elsewhere (``auv-ftc node``
            in other containers or on other machines) and are expected on the domain.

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
        external: Sequence[str] = (),
    ) -> None:
        self.out, self.params_file, self.env = out, params_file, env
        self.external = list(external)
        self.foxglove = foxglove
        self.mu_sources = list(mu_sources)
        self.namespace = contract.normalize_namespace(namespace)
        self.commands = commands or {}
        self.nodes: dict[str, subprocess.Popen[bytes]] = {}
        self.recorder: subprocess.Popen[bytes] | None = None

    def ros_args(self, name: str) -> list[str]:
        """``--ros-args`` of node ``name``: its name, the graph's namespace and clock."""
        return node_ros_args(name, self.namespace)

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
            contract.RECORDER,
            [
                sys.executable,
                "-m",
                RECORDER_MODULE,
                *self.ros_args(contract.RECORDER),
                "-p",
                f"output:={bag}",
                "-p",
                f"security.mu_sources:={json.dumps(self.mu_sources)}",
                *view,
            ],
        )
        for name in NODE_MODULES:
            if name in self.external:
                continue
            own = self.commands.get(name)
            cmd = (
                [*own, *self.ros_args(name), "--params-file", str(self.params_file)]
                if own
                else node_command(name, self.params_file, self.namespace)
            )
            try:
                self.nodes[name] = self._popen(name, cmd)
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
        log = self.out / "logs" / f"{contract.RECORDER}.log"
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            url = foxglove_url_in(log)
            if url:
                return url
            if self.recorder is None or self.recorder.poll() is not None:
                break
            time.sleep(0.1)
        raise LaunchError(
            f"the foxglove server did not start{death_note(self, contract.RECORDER)}", EXIT_NO_GRAPH
        )

    @property
    def announcing(self) -> list[str]:
        """The graph's own nodes, which say when they are ready (an ``--exec`` node may not):
        :meth:`auv_ftc_ros.apps.launcher.supervision.Supervisor.wait_for_nodes`.
        """
        return [n for n in (*NODE_MODULES, contract.RECORDER) if n not in self.commands]

    @property
    def watched(self) -> dict[str, subprocess.Popen[bytes]]:
        """Every process of the run by name, the recorder included."""
        recorder = {contract.RECORDER: self.recorder} if self.recorder is not None else {}
        return {**self.nodes, **recorder}

    def scheduling(self) -> dict[str, dict[str, Any]]:
        """Each process's scheduling now (:func:`scheduling`)."""
        return scheduling({name: p.pid for name, p in self.watched.items()})

    def cpu_seconds(self) -> dict[str, float]:
        """The CPU time each process of the run has used so far (:func:`cpu_seconds`)."""
        return cpu_seconds({name: p.pid for name, p in self.watched.items()})

    def stop_nodes(self) -> dict[str, int | None]:
        """Stop the nodes this launcher started (the recorder goes on); their exit codes."""
        return _stop(self.nodes)

    def stop(self) -> dict[str, int | None]:
        """Stop everything; the recorder last and with time to close the bag."""
        codes = self.stop_nodes()
        if self.recorder is not None:
            codes[contract.RECORDER] = _stop({contract.RECORDER: self.recorder}, timeout=20.0)[
                contract.RECORDER
            ]
        return codes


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


def check_alive(graph: Graph) -> None:
    """Raise :class:`LaunchError` (exit 3) naming the first node of ``graph`` that has died."""
    for name, p in graph.watched.items():
        if p.poll() is not None:
            raise LaunchError(
                f"node '{name}' died (exit code {p.returncode}){death_note(graph, name)}",
                EXIT_NODE_DIED,
            )
