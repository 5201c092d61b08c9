"""The ``auv-ftc bench`` commands (numbers printed, never asserted), and where the offline loop's
time goes (``auv-ftc bench sim --breakdown``).

Breakdown:
Each component is replayed alone on a finished run's inputs: the controller on the recorded
measurements and references, the actuator chain on the recorded commands, the plant on the
recorded torques. The components are deterministic, so a replay repeats the run's arithmetic
exactly (checked: the replayed outputs must equal the recorded ones), and timing a component in
a loop of its own needs no timer inside the closed loop. What the sum leaves of the loop's wall
time is the rest: the loop's own work (recording a row per sample, about 1.5 us) and, mostly,
the components running slower interleaved than alone (caches, CPython's inline caches).
"""

from __future__ import annotations

import argparse
import math
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from auv_ftc_ros.builders.offline import OfflineRun, build_all, configure, run_offline
from auv_ftc_ros.builders.scenario import Scenario
from auv_ftc_ros.core.trajectories import RefSample
from auv_msgs_py.state import measured_state


@dataclass(frozen=True)
class Breakdown:
    """Mean wall time per control period (microseconds) of each part of the offline loop."""

    plant_us: float
    controller_us: float
    chain_us: float
    reference_us: float
    measurement_us: float
    rest_us: float
    steps: int
    substeps: int

    @property
    def total_us(self) -> float:
        """The loop's wall time per control period."""
        return (
            self.plant_us
            + self.controller_us
            + self.chain_us
            + self.reference_us
            + self.measurement_us
            + self.rest_us
        )

    def line(self) -> str:
        """One human line, largest first."""
        parts = {
            f"plant ({self.substeps} RK4 steps)": self.plant_us,
            "controller": self.controller_us,
            "actuator chain": self.chain_us,
            "reference": self.reference_us,
            "measurement": self.measurement_us,
            "rest (loop, interleaving)": self.rest_us,
        }
        body = ", ".join(
            f"{name} {us:.1f} us"
            for name, us in sorted(parts.items(), key=lambda kv: kv[1], reverse=True)
        )
        return f"per control period: {body}; total {self.total_us:.1f} us"


def _timed(fn: Callable[[int], object], n: int) -> float:
    t0 = time.perf_counter()
    for k in range(n):
        fn(k)
    return (time.perf_counter() - t0) / n * 1e6


def breakdown(run: OfflineRun) -> Breakdown:
    """Replay each component of ``run`` alone (fresh parts from its scenario) and time it.

    Raises:
        RuntimeError: if a replay does not reproduce the run (then the timings would not be of
            the same arithmetic), or the run diverged.

    """
    if run.result.diverged:
        raise RuntimeError("cannot break down a run that diverged (it stopped early)")
    s = run.result.series
    n = len(s["t"])
    ts = run.result.control_period_s
    parts = build_all(run.scenario)
    t = s["t"].tolist()
    states = np.column_stack([s[k] for k in ("x", "y", "psi", "u", "v", "r")]).tolist()
    mus = np.column_stack([s["mu_u"], s["mu_r"]]).tolist()
    taus = np.column_stack([s["tau_u"], s["tau_r"]]).tolist()

    traj, ctl, chain, plant = parts.trajectory, parts.controller, parts.chain, parts.plant
    refs: list[RefSample] = [traj.sample(0.0)] * n

    def reference(k: int) -> None:
        refs[k] = traj.sample(t[k])

    outs: list[tuple[float, float]] = [(math.nan, math.nan)] * n

    def controller(k: int) -> None:
        outs[k] = ctl.compute(t[k], states[k], refs[k]).mu

    applied: list[tuple[float, float]] = [(math.nan, math.nan)] * n

    def actuator_chain(k: int) -> None:
        applied[k] = chain.apply(t[k], mus[k]).tau

    sim_states: list[list[float]] = [[]] * n

    def plant_step(k: int) -> None:
        plant.step(taus[k], ts)
        sim_states[k] = plant.state_list()

    def measurement(k: int) -> None:
        measured_state(sim_states[k])

    us_ref = _timed(reference, n)
    us_ctl = _timed(controller, n)
    us_chain = _timed(actuator_chain, n)
    us_plant = _timed(plant_step, n)
    us_meas = _timed(measurement, n)
    if outs != [tuple(m) for m in mus] or applied != [tuple(a) for a in taus]:
        raise RuntimeError("the replay did not reproduce the run: timings would not be comparable")
    rest = run.result.wall_time_s / n * 1e6 - (us_ref + us_ctl + us_chain + us_plant + us_meas)
    return Breakdown(
        plant_us=us_plant,
        controller_us=us_ctl,
        chain_us=us_chain,
        reference_us=us_ref,
        measurement_us=us_meas,
        rest_us=max(rest, 0.0),
        steps=n,
        substeps=plant.substeps(ts),
    )


def _scenario(args: argparse.Namespace, duration: float | None = None) -> Scenario:
    return configure(
        Scenario.load(args.scenario),
        args.controller,
        args.variant,
        args.duration or duration,
        args.overrides,
    )


def bench_sim(args: argparse.Namespace) -> int:
    """``auv-ftc bench sim``: real-time factor of the offline loop over ``--repeat`` runs."""
    scenario = _scenario(args)
    if args.repeat < 1:
        print("auv-ftc bench sim: --repeat must be >= 1", file=sys.stderr)
        return 2
    rtfs, rates = [], []
    for i in range(args.repeat):
        run = run_offline(scenario)
        r = run.result
        steps = len(r.series["t"])
        rtfs.append(r.simulated_s / r.wall_time_s)
        rates.append(steps / r.wall_time_s)
        print(
            f"run {i + 1}/{args.repeat}: {r.simulated_s:.0f} s simulated in {r.wall_time_s:.3f} s "
            f"wall: real-time factor {rtfs[-1]:.1f}, {rates[-1]:.0f} control steps/s"
        )
    print(
        f"bench sim {scenario.name} (Ts {scenario.control_period} s, "
        f"dt {run.metrics['plant_dt_s']} s): real-time factor median {statistics.median(rtfs):.1f} "
        f"best {max(rtfs):.1f}; control steps/s median {statistics.median(rates):.0f}"
    )
    if args.breakdown:
        try:
            print(breakdown(run).line())
        except RuntimeError as exc:
            print(f"bench sim: no breakdown: {exc}", file=sys.stderr)
            return 1
    return 0


def _stage(text: str) -> None:
    """A line on stderr saying what a benchmark does next (the numbers go to stdout)."""
    print(text, file=sys.stderr, flush=True)


def bench_sil(args: argparse.Namespace) -> int:
    """``auv-ftc bench sil``: lock-step real-time factor and equivalence with ``auv-ftc sim``, or
    the real-time loop latency.
    """
    from auv_ftc_ros.apps.launcher import run_sil
    from auv_ftc_ros.apps.progress import Progress

    scenario = _scenario(args, 200.0 if args.mode == "lockstep" else 30.0)
    if args.foxglove:
        return _bench_sil_foxglove(args, scenario)
    progress = Progress(f"bench sil {args.mode}", scenario.duration, after_s=0.0)
    _stage(f"bench sil: starting the graph (five processes) for {scenario.duration:g} s simulated")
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
        _stage("bench sil: the same scenario offline, for the equivalence check")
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


def _cpu_line(what: str, cpu_us: dict[str, float]) -> str:
    """``CPU per sample, WHAT: plant 325, ... us; total 1471 us`` (the processes' user and system
    time from the plant's start to its end, over the samples; empty without ``/proc``).
    """
    if not cpu_us:
        return ""
    parts = ", ".join(f"{n} {v:.0f}" for n, v in sorted(cpu_us.items(), key=lambda kv: -kv[1]))
    return f"CPU per sample, {what}: {parts} us; total {sum(cpu_us.values()):.0f} us"


def _bare_graph_line(samples: int, graph_rate: float, graph_cpu: dict[str, float]) -> None:
    """The bare graph over as many samples (:mod:`auv_ftc_ros.apps.bare_graph`), measured after
    the graph in the same invocation: its rate, and the graph's as a fraction of it (the figure
    of merit: absolute rates move 2.5x over a day on this machine); then each graph's CPU per
    sample and process, which say where the difference is.
    """
    from auv_ftc_ros.apps.bare_graph import bare_graph_rate
    from auv_ftc_ros.apps.launcher.graph import pick_domain_id

    _stage(f"bench sil: the bare graph (same processes, topics and hand-offs), {samples} samples")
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
        _stage(f"bench sil: {scenario.duration:g} s simulated, {how}")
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
        _stage(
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
                "auv_ftc_ros.builders.recording.load_publisher",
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


def bench_campaign(args: argparse.Namespace) -> int:
    """``auv-ftc bench campaign``: simulated seconds per wall second of a campaign of ``--runs``
    paper-scenario runs (batch engine, local pool) against the single-run loop of ``bench sim``,
    both measured in this invocation.
    """
    from auv_ftc_ros.apps.campaign.runner import Execution, run_campaign
    from auv_ftc_ros.apps.campaign.spec import CampaignSpec

    scenario = _scenario(args)
    _stage(f"bench campaign: the single-run loop, {args.repeat} x {scenario.duration:g} s")
    single = [run_offline(scenario).result for _ in range(args.repeat)]
    loop_rate = statistics.median(r.simulated_s / r.wall_time_s for r in single)
    print(
        f"single-run loop ({scenario.name}, {scenario.duration:.0f} s): "
        f"{loop_rate:.1f} simulated s per wall s (median of {args.repeat})"
    )
    spec = CampaignSpec.from_dict(
        {
            "scenario": args.scenario,
            "duration": scenario.duration,
            "runs": args.runs,
            "seed": 1,
            "chunk_size": args.chunk_size,
            "set": list(args.overrides),
            "vary": {
                "start_offset": {
                    "distance": {"loguniform": [1.0, 50.0]},
                    "bearing": {"uniform": [0.0, 6.283185307179586]},
                    "heading": {"uniform": [-3.141592653589793, 3.141592653589793]},
                }
            },
        }
        | ({"controller": args.controller} if args.controller else {})
    )
    with tempfile.TemporaryDirectory(prefix="auv-ftc-bench-campaign-") as tmp:
        summary = run_campaign(spec, Path(tmp) / "c", Execution(args.workers, None, args.engine))
    rate = args.runs * scenario.duration / summary["wall_time_s"]
    print(
        f"campaign: {args.runs} runs of {scenario.duration:.0f} s, {args.workers} workers, "
        f"chunks of {args.chunk_size}, engine {summary['engine']}: {summary['wall_time_s']:.1f} s "
        f"wall, {summary['runs_per_minute']:.0f} runs/min, {rate:.0f} simulated s per wall s"
    )
    print(f"throughput ratio campaign / single-run loop: {rate / loop_rate:.1f}x")
    if args.breakdown:
        print(campaign_breakdown(spec, min(args.chunk_size, args.runs)))
    return 0


BREAKDOWN_S = 10.0  # simulated seconds of the breakdown's chunk


class _ComponentTimer:
    """Wall time spent, and numpy calls made (:mod:`auv_ftc_ros.apps.numpy_calls`, counted
    only in a counted run), in each batch component's per-sample method (the batch loop's
    calls).
    """

    METHODS: ClassVar[dict[str, str]] = {
        "plant": "step",
        "controller": "compute",
        "actuator chain": "apply",
        "reference": "sample",
    }

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(self.METHODS, 0.0)
        self.calls = dict.fromkeys(self.METHODS, 0)

    def wrap(self, name: str, component: Any) -> Any:
        """``component`` with its per-sample method timed (everything else passed through)."""
        from auv_ftc_ros.apps.numpy_calls import COUNTER

        seconds, calls, method = self.seconds, self.calls, self.METHODS[name]

        class Timed:
            def __getattr__(self, attr: str) -> Any:
                value = getattr(component, attr)
                if attr != method:
                    return value

                def timed(*a: Any, **kw: Any) -> Any:
                    c0, t0 = COUNTER.calls, time.perf_counter()
                    out = value(*a, **kw)
                    seconds[name] += time.perf_counter() - t0
                    calls[name] += COUNTER.calls - c0
                    return out

                return timed

        return Timed()


def campaign_breakdown(spec: Any, runs: int) -> str:
    """Where a batch's time goes: one chunk of ``runs`` runs of ``spec`` for
    :data:`BREAKDOWN_S` simulated seconds in this process, each component's per-sample method
    timed (ms per control period; the rest is the loop's own work: stops, metrics, finiteness),
    and the memory per run (``tracemalloc``'s peak while the chunk is built and run as a
    campaign runs it, its error kept per sample, divided by the runs; the kept error grows with
    the duration: 8 bytes a sample), and the numpy calls per control period
    (:func:`_numpy_calls`).
    """
    import tracemalloc

    from auv_ftc_ros.apps.campaign.batch_engine import simulate_scenarios
    from auv_ftc_ros.apps.campaign.rows import run_scenario

    base = spec.base_scenario()
    duration = min(BREAKDOWN_S, base.duration)
    sets = [spec.overrides(spec.draws(r), base) for r in range(runs)]
    sets = [[*s, f"scenario.duration={duration!r}"] for s in sets]
    timer = _ComponentTimer()
    batch = simulate_scenarios([run_scenario(spec, s) for s in sets], wrap=timer.wrap)
    periods = round(duration / batch.result.control_period_s)
    per = {name: sec / periods * 1e3 for name, sec in timer.seconds.items()}
    per["rest (loop)"] = max(batch.result.wall_time_s / periods * 1e3 - sum(per.values()), 0.0)
    body = ", ".join(f"{k} {v:.3f}" for k, v in sorted(per.items(), key=lambda kv: -kv[1]))
    tracemalloc.start()
    kept = simulate_scenarios([run_scenario(spec, s) for s in sets], keep_error=True)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    total = batch.result.wall_time_s / periods * 1e3
    per_run = peak / runs
    at_spec = per_run + (round(base.duration / batch.result.control_period_s) - periods) * 8
    calls = _numpy_calls(spec, sets, kept, periods, total)
    return (
        f"breakdown (one chunk of {runs} runs, {duration:g} s simulated, this process): per "
        f"control period {total:.3f} ms: {body} ms; memory per run {per_run / 1024:.0f} kB at "
        f"{duration:g} s (tracemalloc peak / runs), {at_spec / 1024:.0f} kB at the spec's "
        f"{base.duration:g} s (the kept error: 8 bytes a sample)\n{calls}"
    )


def _numpy_calls(
    spec: Any, sets: list[list[str]], plain: Any, periods: int, period_ms: float
) -> str:
    """The numpy calls per control period of the breakdown's chunk, per component, from a run
    of it counted (:mod:`auv_ftc_ros.apps.numpy_calls`), whose tracking errors must equal the
    ``plain`` run's (its error kept) to the bit, and the mean time a call (of ``period_ms``).
    """
    from auv_ftc_ros.apps.campaign.batch_engine import simulate_scenarios
    from auv_ftc_ros.apps.campaign.rows import run_scenario
    from auv_ftc_ros.apps.numpy_calls import count_arrays, counting_numpy

    timer = _ComponentTimer()

    def counted(name: str, component: Any) -> Any:
        count_arrays(component)
        return timer.wrap(name, component)

    with counting_numpy() as counter:
        batch = simulate_scenarios(
            [run_scenario(spec, s) for s in sets], wrap=counted, keep_error=True
        )
    a, b = plain.result, batch.result
    same = np.array_equal(np.asarray(a.errors), np.asarray(b.errors), equal_nan=True)
    if not (same and np.array_equal(np.asarray(a.switches), np.asarray(b.switches))):
        raise RuntimeError("the counted run differs from the uncounted one: its counts are not its")
    per = {name: n / periods for name, n in timer.calls.items()}
    per["rest (loop, set-up)"] = counter.calls / periods - sum(per.values())
    body = ", ".join(f"{k} {v:.0f}" for k, v in sorted(per.items(), key=lambda kv: -kv[1]))
    per_period = counter.calls / periods
    return (
        f"numpy calls per control period {per_period:.0f} (ufuncs and operators, numpy "
        f"functions, indexing): {body}; {period_ms / per_period * 1e3:.2f} us a call on average"
    )
