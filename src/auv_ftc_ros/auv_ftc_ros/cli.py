"""``auv-ftc``: command-line entry point.

- ``auv-ftc sim``: offline closed loop of a scenario, writing metrics, time series and figures.
- ``auv-ftc bench sim``: real-time factor and control steps per second of the offline loop
  (``--breakdown``: the time per control period of each component).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from auv_ftc_ros.scenario import CONTROLLERS, Scenario, ScenarioError, list_scenarios


class Progress:
    """Progress on stderr for runs longer than a couple of seconds (wall clock, CLI only)."""

    def __init__(self, label: str, total_s: float, after_s: float = 2.0) -> None:
        self.label, self.total, self.after = label, total_s, after_s
        self.t0 = time.monotonic()
        self.shown = False
        self.last_print = 0.0
        self.tty = sys.stderr.isatty()

    def __call__(self, sim_t: float) -> None:
        """Report the simulated time reached."""
        now = time.monotonic() - self.t0
        if now < self.after or (not self.tty and now - self.last_print < 5.0):
            return
        self.last_print, self.shown = now, True
        frac = min(1.0, sim_t / self.total) if self.total > 0 else 1.0
        msg = f"{self.label}: t = {sim_t:7.1f} / {self.total:.1f} s ({100 * frac:3.0f} %)"
        sys.stderr.write(("\r" + msg) if self.tty else (msg + "\n"))
        sys.stderr.flush()

    def done(self) -> None:
        """End the progress line."""
        if self.shown and self.tty:
            sys.stderr.write("\n")


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scenario",
        default="paper",
        help=f"packaged name ({', '.join(list_scenarios())}) or path to a params-file YAML",
    )
    p.add_argument("--duration", type=float, help="override scenario.duration (s)")
    p.add_argument("--controller", choices=CONTROLLERS, help="override controller.type")
    p.add_argument("--variant", choices=("practical", "paper"), help="fxtnn variant")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="NODE.NAME=VALUE",
        help="override a parameter, e.g. actuator_channel.fault.u.loe=0.5 (repeatable, YAML)",
    )


def _cmd_sim(args: argparse.Namespace) -> int:
    from auv_ftc_ros.analysis.figures import write_figures
    from auv_ftc_ros.offline import configure, run_baseline, run_offline, summary_line, write_run

    scenario = configure(
        Scenario.load(args.scenario), args.controller, args.variant, args.duration, args.overrides
    )
    out = Path(args.out)
    progress = Progress("sim", scenario.duration)
    run = run_offline(scenario, progress)
    progress.done()
    write_run(run, out)
    if args.bag:
        from auv_ftc_ros.recording.offline_bag import write_offline_bag

        if (out / "bag").exists():
            raise ScenarioError(f"{out / 'bag'} exists already; choose a new --out")
        write_offline_bag(run, out / "bag")
    runs = [run]
    if args.compare:
        progress = Progress("sim baseline", scenario.duration)
        runs.append(run_baseline(args.scenario, args.duration, args.overrides, out, progress))
        progress.done()
    if not args.no_figures:
        fault = run.metrics["fault_time_s"]
        write_figures(
            [(r.label, r.result.series) for r in runs],
            out / "figures",
            fault if isinstance(fault, float) else None,
        )
    for r in runs:
        print(summary_line(r.metrics))
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from auv_ftc_ros.analysis.bag_run import analyze_bag, link_traffic
    from auv_ftc_ros.analysis.figures import write_figures, write_link_traffic
    from auv_ftc_ros.offline import summary_line, write_json

    out = Path(args.out)
    runs = []
    for path in [args.bag, *args.compare]:
        try:
            run = analyze_bag(path)
        except (FileNotFoundError, ValueError) as exc:
            print(f"auv-ftc: error: {exc}", file=sys.stderr)
            return 2
        if run.metrics is None or run.series is None:
            print(f"auv-ftc: error: {path}: no complete control sample in the bag", file=sys.stderr)
            return 2
        runs.append(run)
    main = runs[0]
    out.mkdir(parents=True, exist_ok=True)
    import numpy as np

    write_json(out / "metrics.json", main.metrics)
    np.savez_compressed(out / "timeseries.npz", **main.series)  # type: ignore[arg-type]
    write_json(out / "fault_timeline.json", main.timeline)
    fault = main.metrics.get("fault_time_s")  # type: ignore[union-attr]
    write_figures(
        [(f"{r.label} ({Path(r.path).name})", r.series) for r in runs],  # type: ignore[misc]
        out / "figures",
        fault if isinstance(fault, float) else None,
        main.timeline,
    )
    traffic = link_traffic(main.contents, main.series)  # type: ignore[arg-type]
    if traffic:
        write_link_traffic(traffic, out / "figures" / "fig8_link_traffic.png", main.timeline)
    for r in runs:
        print(f"{r.path}: {summary_line(r.metrics)}")  # type: ignore[arg-type]
        if r.truncated:
            n = len(r.series["t"])  # type: ignore[index]
            print(f"  bag truncated ({r.note}); analysed {n} complete samples", file=sys.stderr)
    for ev in main.timeline:
        print(f"  t={ev['t']:9.3f} s  {ev['source']}: {ev['what']}")
    return 0


def _cmd_sil(args: argparse.Namespace) -> int:
    from auv_ftc_ros.launcher import main_sil

    return main_sil(args)


def _cmd_bench_sil(args: argparse.Namespace) -> int:
    import os
    import tempfile

    import numpy as np

    from auv_ftc_ros.launcher import pick_domain_id, run_sil
    from auv_ftc_ros.offline import configure, run_offline

    duration = args.duration or (200.0 if args.mode == "lockstep" else 30.0)
    scenario = configure(
        Scenario.load(args.scenario), args.controller, args.variant, duration, args.overrides
    )
    os.environ["ROS_DOMAIN_ID"] = str(pick_domain_id())
    with tempfile.TemporaryDirectory(prefix="auv-ftc-bench-") as tmp:
        res = run_sil(scenario, Path(tmp), args.mode)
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
    else:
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


def _cmd_bench_recorder(args: argparse.Namespace) -> int:
    """A publisher process at ``rate`` x ``topics`` messages/s against the recorder node."""
    import os
    import signal
    import subprocess
    import tempfile

    import yaml

    from auv_ftc_ros.launcher import pick_domain_id

    env = dict(os.environ, ROS_DOMAIN_ID=str(pick_domain_id()))
    with tempfile.TemporaryDirectory(prefix="auv-ftc-bench-rec-") as tmp:
        bag = Path(tmp) / "bag"
        rec = subprocess.Popen(
            [sys.executable, "-m", "auv_ftc_ros.nodes.recorder", "--ros-args", "-p",
             f"output:={bag}"],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        pub = subprocess.run(
            [sys.executable, "-m", "auv_ftc_ros.recording.load_publisher", str(args.rate),
             str(args.seconds), str(args.topics)],
            env=env, capture_output=True, text=True, timeout=300,
        )  # fmt: skip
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


def _cmd_bench_sim(args: argparse.Namespace) -> int:
    from auv_ftc_ros.offline import configure, run_offline

    scenario = configure(
        Scenario.load(args.scenario), args.controller, args.variant, args.duration, args.overrides
    )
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
        from auv_ftc_ros.benchmarks import breakdown

        try:
            print(breakdown(run).line())
        except RuntimeError as exc:
            print(f"bench sim: no breakdown: {exc}", file=sys.stderr)
            return 1
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``auv-ftc`` argument parser."""
    parser = argparse.ArgumentParser(prog="auv-ftc", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("sim", help="offline closed loop: metrics, time series, Figures 1-7")
    _add_run_options(sim)
    sim.add_argument("--out", required=True, help="output directory")
    sim.add_argument("--compare", action="store_true", help="also run the baseline and overlay it")
    sim.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    sim.add_argument("--bag", action="store_true", help="also write DIR/bag (rosbag2, MCAP)")
    sim.set_defaults(func=_cmd_sim)

    ana = sub.add_parser("analyze", help="metrics and Figures 1-7 (+ link traffic) from bags")
    ana.add_argument("bag", help="rosbag2 directory (from auv-ftc sil, sim --bag or ros2 bag)")
    ana.add_argument("--out", required=True, help="output directory")
    ana.add_argument("--compare", nargs="+", default=[], metavar="BAG", help="overlay these runs")
    ana.set_defaults(func=_cmd_analyze)

    sil = sub.add_parser("sil", help="run a scenario over the ROS 2 node graph (four processes)")
    _add_run_options(sil)
    sil.add_argument("--out", required=True, help="output directory")
    sil.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    sil.add_argument("--compare", action="store_true", help="overlay the baseline (run offline)")
    sil.add_argument(
        "--exec",
        action="append",
        default=[],
        metavar="NODE=COMMAND",
        help="run NODE with your own executable (it gets the usual --ros-args); repeatable",
    )
    sil.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    sil.set_defaults(func=_cmd_sil)

    from auv_ftc_ros.param_cli import add_parser as add_param_parser

    add_param_parser(sub)

    bench = sub.add_parser("bench", help="benchmarks (print numbers)")
    bench_sub = bench.add_subparsers(dest="what", required=True)
    bsim = bench_sub.add_parser("sim", help="real-time factor of the offline loop")
    _add_run_options(bsim)
    bsim.add_argument("--repeat", type=int, default=3, help="number of runs (default 3)")
    bsim.add_argument(
        "--breakdown",
        action="store_true",
        help="also time each component alone (plant, controller, chain, ...) per control period",
    )
    bsim.set_defaults(func=_cmd_bench_sim)
    bsil = bench_sub.add_parser(
        "sil", help="lock-step real-time factor (and equivalence) or real-time loop latency"
    )
    _add_run_options(bsil)
    bsil.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    bsil.set_defaults(func=_cmd_bench_sil)
    brec = bench_sub.add_parser("recorder", help="recorder throughput: messages/s without loss")
    brec.add_argument(
        "--rate", type=float, default=2000.0, help="samples per second (default 2000)"
    )
    brec.add_argument("--topics", type=int, default=5, help="topics per sample, 1..5 (default 5)")
    brec.add_argument("--seconds", type=float, default=5.0, help="duration (default 5 s)")
    brec.set_defaults(func=_cmd_bench_recorder)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code (2 for a refused scenario or argument)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ScenarioError as exc:
        print(f"auv-ftc: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("auv-ftc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
