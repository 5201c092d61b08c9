"""``auv-ftc bench live``: what live changes and graph visitors cost a running graph.

Runs ``auv-ftc sil`` and, while it runs, what a user does every day against it: ``auv-ftc param
set`` calls (the CLI, a process each), plain rclpy parameter-client calls (a participant each,
created with ROS's default discovery and transports, as ``ros2 param set --no-daemon`` does), and
a participant that joins the domain and leaves again every ``--join-period`` seconds (a ``ros2
node list``, a ``ros2 topic echo``). It prints the run's deadline misses, loop latency, fail-safe
samples and the samples the bag holds, and how many of the calls succeeded. ``--transport shm``
runs the graph on rmw_fastrtps's own shared-memory setup instead of the loopback UDP profile, for
the A/B of :mod:`auv_msgs_py.transport`.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from auv_ftc_ros.bench.common import stage

# the parameter set live: a channel parameter (its change rebuilds the chain) that no value here
# makes the run fail safe; cycled so that every call changes it
PARAMETER = ("/actuator_channel", "failsafe.timeout", (0.6, 0.7, 0.8, 0.9))
START_S = 6.0  # s after the launch before the first call: the graph is up and running
AUV_FTC = (sys.executable, "-m", "auv_ftc_ros.apps.cli")  # this install's, whatever PATH says


def _cli_calls(out: list[str], n: int, span: float, domain: int) -> None:
    node, name, values = PARAMETER
    start = time.monotonic()
    for i in range(n):
        time.sleep(max(0.0, start + (i + 0.5) * span / n - time.monotonic()))
        cmd = [*AUV_FTC, "param", "set", node, name, str(values[i % len(values)])]
        cmd += ["--domain-id", str(domain)]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        out.append("ok" if done.returncode == 0 else done.stderr.strip()[-200:])


def _participant(domain: int) -> Any:
    """A context on ``domain`` with ROS's own transports (rmw_fastrtps's, shared memory
    included), not this project's profile: what a user's tool brings to the graph.
    """
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    return ctx


def _client_calls(out: list[str], n: int, span: float, domain: int) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    node_name, name, values = PARAMETER
    start = time.monotonic()
    for i in range(n):
        time.sleep(max(0.0, start + (i + 0.25) * span / n - time.monotonic()))
        ctx = _participant(domain)
        node = rclpy.create_node(f"bench_live_client_{i}", context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        try:
            executor.add_node(node)
            client = AsyncParameterClient(node, node_name)
            if not client.wait_for_services(timeout_sec=20.0):
                out.append("no parameter service")
                continue
            future = client.set_parameters([Parameter(name, value=values[(i + 2) % len(values)])])
            executor.spin_until_future_complete(future, timeout_sec=20.0)
            ok = future.done() and future.result().results[0].successful
            out.append("ok" if ok else "refused or unanswered")
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)


def _visitors(out: list[str], span: float, period: float, domain: int) -> None:
    import rclpy

    start, i = time.monotonic(), 0
    while (i + 1) * period <= span:
        time.sleep(max(0.0, start + i * period + period / 2 - time.monotonic()))
        ctx = _participant(domain)
        node = rclpy.create_node(f"bench_live_visitor_{i}", context=ctx)
        try:
            time.sleep(1.0)  # long enough to be discovered, and to discover the graph
            out.append("ok")
        finally:
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)
        i += 1


def bench_live(args: argparse.Namespace) -> int:
    """Run the graph with live changes and visitors beside it; print what they cost."""
    domain = int(os.environ.get("ROS_DOMAIN_ID") or 100 + os.getpid() % 100)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), AUV_FTC_DDS_TRANSPORT=args.transport)
    # the visitors' and clients' reach: the environment's, else the one this project's docs give
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = [*AUV_FTC, "sil", "--mode", args.mode, "--duration", str(args.duration)]
        cmd += ["--scenario", args.scenario, "--out", str(out), "--no-figures"]
        cmd += [f"--set={s}" for s in args.overrides or ()]  # --vehicle among them
        stage(f"bench live: {' '.join(cmd)} (transport {args.transport}, domain {domain})")
        sil = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            time.sleep(START_S)
            # calls spread over the simulated run's wall time (lock-step runs faster than real
            # time: the span is what real time would take, cut to the run's own length)
            span = max(1.0, args.duration - START_S - 4.0)
            if args.mode == "lockstep":
                span = min(span, args.span)
            results: dict[str, list[str]] = {"cli": [], "rclpy": [], "visitors": []}
            workers = [
                threading.Thread(target=_cli_calls, args=(results["cli"], args.cli, span, domain)),
                threading.Thread(
                    target=_client_calls, args=(results["rclpy"], args.clients, span, domain)
                ),
                threading.Thread(
                    target=_visitors, args=(results["visitors"], span, args.join_period, domain)
                ),
            ]
            for w in workers:
                w.start()
            for w in workers:
                w.join()
            _, err = sil.communicate(timeout=args.duration * 3 + 120)
        finally:
            if sil.poll() is None:
                sil.kill()
                sil.wait()
        metrics_file = out / "metrics.json"
        if not metrics_file.exists():
            print(err.decode()[-2000:], file=sys.stderr)
            print("bench live: the run wrote no metrics.json", file=sys.stderr)
            return 1
        m = json.loads(metrics_file.read_text())
    for what, got in results.items():
        ok = got.count("ok")
        failed = sorted(set(g for g in got if g != "ok"))
        print(
            f"{what}: {ok} of {len(got)} succeeded" + (f" ({'; '.join(failed)})" if failed else "")
        )
    published = m.get("samples_published")
    print(
        f"graph ({args.mode}, {args.transport}): exit {m.get('exit_code')}, deadline misses "
        f"{m.get('deadline_misses', 'n/a')}, latency max {m.get('latency_max_ms', 'n/a')} ms, "
        f"fail-safe samples {m.get('failsafe_without_command')}, samples in the bag "
        f"{m.get('samples_recorded_complete')} of {published}"
    )
    return 0 if m.get("exit_code") == 0 else 1
