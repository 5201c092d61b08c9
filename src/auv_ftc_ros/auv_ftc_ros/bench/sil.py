"""``auv-ftc bench sil`` (the graph's lock-step rate against the bare graph, its equivalence with
``auv-ftc sim``, the real-time loop latency, the live view's cost) and ``auv-ftc bench recorder``.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from auv_ftc_ros.bench.common import scenario_of, stage
from auv_ftc_ros.builders.offline import run_offline


def bench_sil(args: argparse.Namespace) -> int:
    """``auv-ftc bench sil``: lock-step real-time factor and equivalence with ``auv-ftc sim``, or
    the real-time loop latency.
    """
    from auv_ftc_ros.apps.launcher import run_sil
    from auv_ftc_ros.apps.progress import Progress

    scenario = scenario_of(args, 200.0 if args.mode == "lockstep" else 30.0)
    if args.foxglove:
        return _bench_sil_foxglove(args, scenario)
    progress = Progress(f"bench sil {args.mode}", scenario.duration, after_s=0.0)
    stage(f"bench sil: starting the graph (five processes) for {scenario.duration:g} s simulated")
    with tempfile.TemporaryDirectory(prefix="auv-ftc-bench-") as tmp:
        res = run_sil(scenario, Path(tmp), args.mode, progress=progress)
    progress.done()
    if res.metrics is None or res.series is None:
        print(f"bench sil: no data ({res.message})", file=sys.stderr)
        return 1
    m = res.metrics
    n = len(res.series["t"])
    print(
        f"bench sil {args.mode} {scenario.name} (Ts {scenario.control_period} s, four processes): "
        f"{m['simulated_s']:.1f} s simulated in {m['wall_time_s']:.2f} s wall, "
        f"real-time factor {m['real_time_factor']:.2f}, {n / m['wall_time_s']:.0f} control steps/s"
    )
    if args.mode == "realtime":
        print(scheduling_line(m.get("scheduling", {})))
        print(
            f"loop latency (odometry out -> tau in, at the plant): median "
            f"{m.get('latency_median_ms', float('nan')):.3f} ms, p99 "
            f"{m.get('latency_p99_ms', float('nan')):.3f} ms, max "
            f"{m.get('latency_max_ms', float('nan')):.3f} ms; deadline misses "
            f"{m.get('deadline_misses', float('nan')):.0f} of {n}"
        )
    print(
        f"source pinning: {m.get('held_samples', 0)} samples held for a late node name (longest "
        f"{m.get('longest_hold_s', 0.0):.3f} s), {m.get('foreign_commands', 0)} foreign commands, "
        f"{m.get('failsafe_without_command', 0)} samples answered by the fail-safe"
    )
    if args.mode == "lockstep":
        _bare_graph_line(n, n / m["wall_time_s"], m.get("cpu_us_per_sample", {}))
        stage("bench sil: the same scenario offline, for the equivalence check")
        off = run_offline(scenario).result.series
        common = [k for k in off if k in res.series]
        same_len = len(off["t"]) == n
        worst = (
            max(float(np.max(np.abs(res.series[k] - off[k]))) for k in common) if same_len else None
        )
        print(
            f"equivalence with auv-ftc sim: {n} of {len(off['t'])} samples, {len(common)} signals, "
            f"max |difference| {worst if worst is not None else 'n/a (length differs)'}"
        )
    return 0 if res.code == 0 else res.code


def scheduling_line(scheduling: dict[str, Any]) -> str:
    """``scheduling: plant SCHED_FIFO 49 locked, ...`` (each process as the run started)."""
    parts = []
    for name, got in sorted(scheduling.items()):
        lock = "locked" if got.get("memory_locked") else "not locked"
        refused = f" (refused: {got['refused']})" if got.get("refused") else ""
        parts.append(f"{name} {got.get('policy')} {got.get('priority')} {lock}{refused}")
    return "scheduling: " + (", ".join(parts) if parts else "n/a (no /proc)")


def _cpu_line(what: str, cpu_us: dict[str, float]) -> str:
    """``CPU per sample, WHAT: plant 325, ... us; total 1471 us`` (the processes' user and system
    time from the plant's start to its end, over the samples; empty without ``/proc``).
    """
    if not cpu_us:
        return ""
    parts = ", ".join(f"{n} {v:.0f}" for n, v in sorted(cpu_us.items(), key=lambda kv: -kv[1]))
    return f"CPU per sample, {what}: {parts} us; total {sum(cpu_us.values()):.0f} us"


def _bare_graph_line(samples: int, graph_rate: float, graph_cpu: dict[str, float]) -> None:
    """The bare graph over as many samples (:mod:`auv_ftc_ros.bench.bare_graph`), measured after
    the graph in the same invocation: its rate, and the graph's as a fraction of it (the figure
    of merit: absolute rates move 2.5x over a day on this machine); then each graph's CPU per
    sample and process, which say where the difference is.
    """
    from auv_ftc_ros.apps.launcher.graph import pick_domain_id
    from auv_ftc_ros.bench.bare_graph import bare_graph_rate

    stage(f"bench sil: the bare graph (same processes, topics and hand-offs), {samples} samples")
    bare, bare_cpu = bare_graph_rate(samples, pick_domain_id())
    print(
        f"bare graph (five processes, the contract's topics, types, QoS and lock-step hand-offs, "
        f"trivial callbacks, EventsExecutor): {bare:.0f} samples/s; the graph {graph_rate:.0f} "
        f"samples/s = {graph_rate / bare:.2f} of the bare graph"
    )
    for line in (_cpu_line("the graph", graph_cpu), _cpu_line("the bare graph", bare_cpu)):
        if line:
            print(line)


def _bench_sil_foxglove(args: argparse.Namespace, scenario: Any) -> int:
    """Lock-step RTF without and with the live view and one client showing the shipped layout."""
    import threading

    from auv_ftc_ros.apps.launcher import run_sil

    rates, received = [], 0
    for with_view in (False, True):
        how = "with --foxglove and one client" if with_view else "without the live view"
        stage(f"bench sil: {scenario.duration:g} s simulated, {how}")
        with tempfile.TemporaryDirectory(prefix="auv-ftc-bench-") as tmp:
            stop, counts = threading.Event(), [0]
            if with_view:
                reader = threading.Thread(target=_layout_client, args=(Path(tmp), stop, counts))
                reader.start()
            res = run_sil(
                scenario, Path(tmp), args.mode, foxglove=("127.0.0.1", 0) if with_view else None
            )
            stop.set()
            if with_view:
                reader.join(timeout=30)
                received = counts[0]
        if res.metrics is None or not res.metrics.get("real_time_factor"):
            print(f"bench sil: no data ({res.message})", file=sys.stderr)
            return 1
        rates.append(float(res.metrics["real_time_factor"]))
    print(
        f"bench sil {args.mode} {scenario.name}: real-time factor {rates[0]:.2f} without the "
        f"live view, {rates[1]:.2f} with --foxglove and one client ({received} messages "
        f"received): {100 * (rates[1] / rates[0] - 1):+.1f} %"
    )
    return 0


def _layout_topics() -> set[str]:
    """The topics the shipped layout (``foxglove/auv_ftc.json``) shows: a user's client."""
    import json

    from auv_ftc_ros.builders.scenario import share_dirs

    layout = json.loads((share_dirs("foxglove")[0] / "auv_ftc.json").read_text())
    topics: set[str] = set()
    if any(panel.startswith("3D!") for panel in layout["configById"]):
        topics.add("/tf")  # a 3D panel subscribes to the transforms by itself
    for cfg in layout["configById"].values():
        topics |= {p["value"].split(".")[0] for p in cfg.get("paths", [])}
        topics |= set(cfg.get("topics", {}))
        topics |= {cfg[k] for k in ("topicPath", "topicToRender") if k in cfg}
    return topics


def _layout_client(out: Path, stop: Any, counts: list[int]) -> None:
    """A Foxglove client (the ``websockets`` package) that subscribes to what the shipped
    layout shows and reads all of it.
    """
    import json

    from websockets.sync.client import connect
    from websockets.typing import Subprotocol

    from auv_ftc_ros.apps.launcher.graph import foxglove_url_in

    shown, log, url = _layout_topics(), out / "logs" / "recorder.log", None
    while url is None and not stop.is_set():
        url = foxglove_url_in(log)
        time.sleep(0.05)
    if url is None:
        return
    with connect(url, subprotocols=[Subprotocol("foxglove.sdk.v1")], max_size=None) as ws:
        sub = 0
        while not stop.is_set():
            try:
                m = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except Exception:  # the server went away at the end of the run
                return
            if isinstance(m, bytes):
                counts[0] += 1
                continue
            msg = json.loads(m)
            if msg.get("op") == "advertise":
                subs = []
                for ch in msg["channels"]:
                    if ch["topic"] in shown:
                        sub += 1
                        subs.append({"id": sub, "channelId": ch["id"]})
                ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))


def bench_recorder(args: argparse.Namespace) -> int:
    """``auv-ftc bench recorder``: a publisher process at ``rate`` x ``topics`` messages/s
    against the recorder node; how many it recorded.
    """
    import yaml

    from auv_ftc_ros.apps.launcher.graph import child_environment, pick_domain_id

    env = child_environment(pick_domain_id())
    with tempfile.TemporaryDirectory(prefix="auv-ftc-bench-rec-") as tmp:
        bag = Path(tmp) / "bag"
        stage(
            f"bench recorder: {args.rate:g} samples/s x {args.topics} topics for "
            f"{args.seconds:g} s into a recorder node"
        )
        rec = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "auv_ftc_ros.nodes.recorder",
                "--ros-args",
                "-p",
                f"output:={bag}",
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        pub = subprocess.run(
            [
                sys.executable,
                "-m",
                "auv_ftc_ros.bench.load_publisher",
                str(args.rate),
                str(args.seconds),
                str(args.topics),
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=60)
        if pub.returncode != 0 or "PUBLISHED" not in pub.stdout:
            print(f"bench recorder: publisher failed: {pub.stderr[-500:]}", file=sys.stderr)
            return 1
        published, elapsed = pub.stdout.split("PUBLISHED")[1].split()[:2]
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        counts = {
            t["topic_metadata"]["name"]: t["message_count"]
            for t in meta["topics_with_message_count"]
        }
    n, secs = int(published), float(elapsed)
    recorded = sum(v for k, v in counts.items() if k.startswith("/auv/"))
    print(
        f"bench recorder: {args.topics} topics x {n} samples in {secs:.2f} s "
        f"({args.topics * n / secs:.0f} msgs/s offered): recorded {recorded} of "
        f"{args.topics * n} ({'lossless' if recorded == args.topics * n else 'LOST MESSAGES'})"
    )
    return 0
