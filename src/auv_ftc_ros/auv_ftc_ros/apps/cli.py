"""``auv-ftc``: command-line entry point, one function per command adding its parser
(``_add_sim``, ...) and one running it (``_cmd_sim``, ...): ``sim`` (offline closed loop),
``analyze`` (bags), ``sil`` (the node graph), ``node`` (one node of it, for a graph spread over
containers), ``campaign``, ``scorecard`` (a law judged over a versioned battery), ``param`` /
``params`` (live parameters, the parameter table) and ``bench``.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from auv_ftc_ros.apps.progress import Progress
from auv_ftc_ros.bench.cli import add_bench_parser
from auv_ftc_ros.builders.plugins import find_plugin
from auv_ftc_ros.builders.scenario import Scenario, envelope_note, list_scenarios
from auv_ftc_ros.core.controllers.fxtnn import VARIANTS
from auv_msgs_py import contract
from auv_msgs_py.params import ScenarioError

if TYPE_CHECKING:  # for the annotations only: the commands import the runner when they run
    from auv_ftc_ros.apps.campaign.runner import Execution


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scenario",
        default="paper",
        help=f"packaged name ({', '.join(list_scenarios())}) or path to a params-file YAML",
    )
    p.add_argument("--duration", type=float, help="override scenario.duration (s)")
    p.add_argument(
        "--controller",
        metavar="NAME",
        help="override controller.type: a built-in (fxtnn, baseline, los_pid, open_loop) or an "
        "installed plug-in (auv-ftc params controller lists them; docs/your-controller.md)",
    )
    p.add_argument("--variant", choices=VARIANTS, help="fxtnn variant")
    _add_set(p, "override a parameter, e.g. actuator_channel.fault.u.loe=0.5 (repeatable, YAML)")
    _add_vehicle(p)


class _Vehicle(argparse.Action):
    """``--vehicle NAME|PATH``: ``--set plant.vehicle=...`` (a file's path made absolute, so
    the nodes of ``sil``, started elsewhere, find it too).
    """

    def __call__(self, parser: Any, ns: argparse.Namespace, value: Any, option: Any = None) -> None:
        path = Path(str(value)).expanduser()
        name = str(path.resolve()) if path.suffix in (".yaml", ".yml") and path.is_file() else value
        ns.overrides = [*getattr(ns, "overrides", []), f"plant.vehicle={name}"]


def _add_vehicle(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--vehicle",
        action=_Vehicle,
        metavar="NAME|PATH",
        help="the vehicle: paper (default), a packaged one (otter, paper_mismatch, remus100), "
        "a plug-in's (auv_ftc.vehicles) or a vehicle file (docs/vehicles.md); the same as --set "
        "plant.vehicle=...",
    )


def _add_set(p: argparse.ArgumentParser, text: str) -> None:
    """``--set NODE.NAME=VALUE`` (repeatable) into ``args.overrides``."""
    p.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="NODE.NAME=VALUE", help=text
    )


def _configured(args: argparse.Namespace) -> tuple[Scenario, list[str]]:
    """The run's scenario and the ``--compare`` list, every configuration built and checked
    (exit 2 with the reason, before anything runs or is written).
    """
    from auv_ftc_ros.builders.offline import check_configurations, configure

    scenario = configure(
        Scenario.load(args.scenario), args.controller, args.variant, args.duration, args.overrides
    )
    compared = _compare_list(getattr(args, "compare", None))  # `node` has no --compare
    check_configurations(scenario, compared, args.scenario, args.duration, args.overrides)
    note = envelope_note(scenario)
    if note is not None:
        print(f"auv-ftc {args.command}: note: {note}", file=sys.stderr)
    return scenario, compared


def _notes(runs: Iterable[tuple[str, Mapping[str, Any]]]) -> list[str]:
    """What the figures must say about the runs (a divergence: where and why)."""
    from auv_ftc_ros.apps.analysis.figures import divergence_note

    return [n for label, m in runs if (n := divergence_note(label, m)) is not None]


def _cmd_sim(args: argparse.Namespace) -> int:
    from auv_ftc_ros.builders.offline import run_comparison, run_offline, summary_line, write_run

    scenario, compared = _configured(args)
    out = Path(args.out)
    if args.bag and (out / "bag").exists():
        raise ScenarioError(f"{out / 'bag'} exists already; choose a new --out")
    progress = Progress("sim", scenario.duration)
    run = run_offline(scenario, progress)
    progress.done()
    write_run(run, out)
    if args.bag:
        from auv_ftc_ros.builders.recording.offline_bag import write_offline_bag

        write_offline_bag(run, out / "bag")
    runs = [run]
    for name in compared:
        progress = Progress(f"sim {name}", scenario.duration)
        runs.append(
            run_comparison(name, args.scenario, args.duration, args.overrides, out, progress)
        )
        progress.done()
    if not args.no_figures:
        from auv_ftc_ros.apps.analysis.figures import write_figures  # matplotlib: 1.4 s to import

        fault = run.metrics["fault_time_s"]
        write_figures(
            [(r.label, r.result.series) for r in runs],
            out / "figures",
            fault if isinstance(fault, float) else None,
            notes=_notes((r.label, r.metrics) for r in runs),
        )
    for r in runs:
        print(summary_line(r.metrics))
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from auv_ftc_ros.apps.analysis.bag_run import analyze_bag
    from auv_ftc_ros.builders.offline import save_series, summary_line, write_json

    out = Path(args.out)
    runs = []  # (bag run, its series, its metrics): a bag without samples is refused
    for path in [args.bag, *args.compare]:
        print(f"auv-ftc analyze: reading {path}", file=sys.stderr, flush=True)
        try:
            run = analyze_bag(path)
        except (FileNotFoundError, ValueError) as exc:
            print(f"auv-ftc: error: {exc}", file=sys.stderr)
            return 2
        if run.metrics is None or run.series is None or run.contents is None:
            print(f"auv-ftc: error: {path}: no complete control sample in the bag", file=sys.stderr)
            return 2
        runs.append((run, run.series, run.metrics, run.contents))
    main, series, metrics, _ = runs[0]
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "metrics.json", metrics)
    save_series(out / "timeseries.npz", series)
    write_json(out / "fault_timeline.json", main.timeline)
    if not args.no_figures:
        _analysis_figures(runs, out)
    for r, s, m, _ in runs:
        print(f"{r.path}: {summary_line(m)}")
        if r.truncated:
            print(
                f"  bag truncated ({r.note}); analysed {len(s['t'])} complete samples",
                file=sys.stderr,
            )
    for ev in main.timeline:
        print(f"  t={ev['t']:9.3f} s  {ev['source']}: {ev['what']}")
    return 0


def _analysis_figures(runs: list[tuple[Any, Any, Any, Any]], out: Path) -> None:
    """``analyze``'s figures: 1-7 of every run, the link traffic and the scene of the first."""
    from auv_ftc_ros.apps.analysis.bag_run import link_traffic
    from auv_ftc_ros.apps.analysis.figures import write_figures, write_link_traffic
    from auv_ftc_ros.apps.analysis.scene_figure import write_scene_figure

    main, series, metrics, contents = runs[0]
    fault = metrics.get("fault_time_s")
    print(f"auv-ftc analyze: figures into {out / 'figures'}", file=sys.stderr, flush=True)
    write_figures(
        [(f"{r.label} ({Path(r.path).name})", s) for r, s, _, _ in runs],
        out / "figures",
        fault if isinstance(fault, float) else None,
        main.timeline,
        _notes((f"{r.label} ({Path(r.path).name})", m) for r, _, m, _ in runs),
    )
    traffic = link_traffic(contents, series, main.namespace)
    if traffic:
        write_link_traffic(traffic, out / "figures" / "fig8_link_traffic.png", main.timeline)
    markers = contract.resolve(contract.SCENE_MARKERS.name, main.namespace)
    write_scene_figure(contents, markers, out / "figures" / "fig9_scene.png")


def _cmd_sil(args: argparse.Namespace) -> int:
    from auv_ftc_ros.apps.launcher import parse_endpoint, run_sil
    from auv_ftc_ros.apps.launcher.codes import EXIT_CONFIG, EXIT_OK
    from auv_ftc_ros.apps.launcher.graph import pick_domain_id
    from auv_ftc_ros.builders.offline import run_comparison, summary_line

    if args.cpus:  # each node of the sample path (applied in real time: realtime.enabled)
        from auv_ftc_ros.apps.launcher import REALTIME_NODES

        args.overrides += [f'{node}.realtime.cpus="{args.cpus}"' for node in REALTIME_NODES]
    scenario, compared = _configured(args)  # a bad parameter is refused before any process starts
    foxglove = parse_endpoint(args.foxglove) if args.foxglove else None
    commands = {}
    for item in args.exec:
        name, sep, cmd = item.partition("=")
        if not sep or not cmd.strip():
            print(f"auv-ftc: error: --exec expects NODE=COMMAND, got {item!r}", file=sys.stderr)
            return EXIT_CONFIG
        commands[name] = shlex.split(cmd)
    domain = pick_domain_id()
    where = f", namespace {args.namespace}" if args.namespace else ""
    print(
        f"auv-ftc sil: {scenario.name}, mode {args.mode}, ROS_DOMAIN_ID={domain}{where}",
        file=sys.stderr,
    )
    external = _external_nodes(args.external)
    progress = Progress(f"sil {args.mode}", scenario.duration)
    res = run_sil(
        scenario,
        Path(args.out),
        args.mode,
        progress=progress,
        commands=commands,
        domain_id=domain,
        namespace=args.namespace,
        foxglove=foxglove,
        external=external,
    )
    progress.done()
    if res.metrics is not None and res.series is not None:
        print(summary_line(res.metrics))
    runs, metrics = [], []
    if res.series is not None and res.metrics is not None:
        runs.append((f"{res.metrics['controller']}/{res.metrics['variant']} (SIL)", res.series))
        metrics.append((runs[-1][0], res.metrics))
    for name in compared if res.code == EXIT_OK else []:
        cmp_run = run_comparison(name, args.scenario, args.duration, args.overrides, Path(args.out))
        runs.append((cmp_run.label + " (offline)", cmp_run.result.series))
        metrics.append((runs[-1][0], cmp_run.metrics))
        print(summary_line(cmp_run.metrics))
    if runs and not args.no_figures:
        from auv_ftc_ros.apps.analysis.figures import write_figures  # matplotlib: 1.4 s to import

        fault = res.metrics.get("fault_time_s") if res.metrics else None
        write_figures(
            runs,
            Path(args.out) / "figures",
            fault if isinstance(fault, float) else None,
            notes=_notes(metrics),
        )
    if res.code != EXIT_OK:
        print(f"auv-ftc sil: {res.message}", file=sys.stderr)
    return res.code


def _external_nodes(items: Sequence[str]) -> list[str]:
    """``--external plant,controller --external reference`` (or ``all``) as node names."""
    names = [n.strip() for item in items for n in item.split(",") if n.strip()]
    return list(contract.NODES) if "all" in names else names


def _cmd_node(args: argparse.Namespace) -> int:
    from auv_ftc_ros.apps.launcher import prepare
    from auv_ftc_ros.apps.launcher.graph import node_command

    scenario, _ = _configured(args)  # a bad parameter is refused before the node starts
    node_scn, _ = prepare(scenario, args.mode)
    try:
        namespace = contract.normalize_namespace(args.namespace)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    if args.params_out:
        params_file = Path(args.params_out)
    else:
        fd, name = tempfile.mkstemp(prefix=f"auv-ftc-{args.node}-", suffix=".yaml")
        os.close(fd)
        params_file = Path(name)
    params_file.write_text(node_scn.to_yaml(namespace))
    cmd = node_command(args.node, params_file, namespace)
    print(f"auv-ftc node: {' '.join(cmd)}", file=sys.stderr, flush=True)
    os.execv(cmd[0], cmd)  # the node is this process from here on (signals reach it directly)


def _add_compare(parser: argparse.ArgumentParser, text: str) -> None:
    """``--compare [CTRL[,CTRL...]]``, the same in ``sim``, ``sil`` and ``campaign``."""
    parser.add_argument(
        "--compare", nargs="?", const="baseline", metavar="CTRL[,CTRL...]", help=text
    )


def _compare_list(value: str | None) -> list[str]:
    """``--compare`` alone means the baseline; ``--compare baseline,los_pid`` lists them."""
    if value is None:
        return []
    names = [n.strip() for n in value.split(",") if n.strip()]
    if not names:
        raise ScenarioError("--compare: empty list; give CTRL[,CTRL...] or nothing (the baseline)")
    for name in names:
        try:
            find_plugin(name)
        except ScenarioError as exc:
            raise ScenarioError(f"--compare: {exc}") from None
    return names


def _cmd_campaign(args: argparse.Namespace) -> int:
    from auv_ftc_ros.apps.campaign.runner import (
        compare_spec,
        run_campaign,
        side_by_side,
        write_outputs,
    )
    from auv_ftc_ros.apps.campaign.spec import CampaignSpec

    spec = CampaignSpec.load(args.spec, args.overrides, args.seed)
    if args.chunk_size is not None:
        if args.chunk_size < 1:
            raise ScenarioError("--chunk-size must be >= 1")
        spec.chunk_size = args.chunk_size
    execution = _execution(args)
    if args.runs is not None and args.runs < 1:
        raise ScenarioError("--runs must be >= 1")
    controllers = _compare_list(args.compare)
    specs = {spec.controller or "default": spec}
    for name in controllers:
        specs[name] = compare_spec(spec, name)
    for s in specs.values():
        if args.runs is not None:
            s.runs = min(s.runs, args.runs)  # runs 0..N-1: the same draws as in the full campaign
    out = Path(args.out)
    outs = {}
    for i, (label, s) in enumerate(specs.items()):
        where = out if i == 0 else out / "compare" / label
        summary = run_campaign(s, where, execution, resume=args.resume)
        if not args.no_figures:
            write_outputs(s, where, summary, execution.workers)
        outs[label] = where
        ci = summary["converged_ci95"]
        print(
            f"campaign {s.scenario} {label}: converged {summary['converged']}/{summary['runs']} "
            f"({100 * summary['converged_fraction']:.1f} %, 95 % CI {100 * ci[0]:.1f}-"
            f"{100 * ci[1]:.1f} %), refused {summary['refused']}, diverged {summary['diverged']}"
            + (f", {summary['runs_per_minute']:.0f} runs/min" if summary["runs_per_minute"] else "")
        )
    if len(outs) > 1:
        side_by_side(specs, outs, out)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``auv-ftc`` argument parser: one function per command adds its own."""
    parser = argparse.ArgumentParser(
        prog="auv-ftc",
        description="SIL testbed for fault-tolerant quantized AUV control: run the paper's "
        "scenarios offline (sim) or over the ROS 2 node graph (sil), analyse bags, run campaigns "
        "and scorecards, "
        "set parameters of a running graph, list every parameter, benchmark.",
        epilog="Each command has its own --help. Docs: README.md and docs/ in the repository.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_add_sim, _add_analyze, _add_sil, _add_node, _add_campaign, _add_scorecard):
        add(sub)
    from auv_ftc_ros.apps.param_cli import add_parser as add_param_parser
    from auv_ftc_ros.apps.params_doc import add_parser as add_params_doc_parser

    add_param_parser(sub)
    add_params_doc_parser(sub)
    add_bench_parser(sub, _add_run_options)
    return parser


def _add_sim(sub: Any) -> None:
    """``auv-ftc sim``."""
    sim = sub.add_parser("sim", help="offline closed loop: metrics, time series, Figures 1-7")
    _add_run_options(sim)
    sim.add_argument("--out", required=True, help="output directory")
    _add_compare(sim, "also run these controllers offline and overlay them (default: baseline)")
    sim.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    sim.add_argument("--bag", action="store_true", help="also write DIR/bag (rosbag2, MCAP)")
    sim.set_defaults(func=_cmd_sim)


def _add_analyze(sub: Any) -> None:
    """``auv-ftc analyze``."""
    ana = sub.add_parser("analyze", help="metrics and Figures 1-7 (+ link traffic) from bags")
    ana.add_argument("bag", help="rosbag2 directory (from auv-ftc sil, sim --bag or ros2 bag)")
    ana.add_argument("--out", required=True, help="output directory")
    ana.add_argument("--compare", nargs="+", default=[], metavar="BAG", help="overlay these runs")
    ana.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    ana.set_defaults(func=_cmd_analyze)


def _add_sil(sub: Any) -> None:
    """``auv-ftc sil``."""
    sil = sub.add_parser("sil", help="run a scenario over the ROS 2 node graph (four processes)")
    _add_run_options(sil)
    sil.add_argument("--out", required=True, help="output directory")
    sil.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    sil.add_argument(
        "--cpus",
        metavar="LIST",
        help="real time: the CPUs the graph's four nodes may run on, e.g. 1 or 0,1 "
        "(realtime.cpus; docs/performance.md)",
    )
    _add_compare(sil, "overlay these controllers, run offline (default: baseline)")
    sil.add_argument(
        "--exec",
        action="append",
        default=[],
        metavar="NODE=COMMAND",
        help="run NODE with your own executable (it gets the usual --ros-args); repeatable",
    )
    sil.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    sil.add_argument(
        "--namespace",
        default="",
        metavar="NAME",
        help="run the graph under /NAME (nodes, topics, clock), e.g. to share a domain",
    )
    sil.add_argument(
        "--foxglove",
        nargs="?",
        const="127.0.0.1:8765",
        metavar="[HOST:]PORT",
        help="serve the live view to Foxglove / Lichtblick (alone: 127.0.0.1:8765; port 0: any)",
    )
    sil.add_argument(
        "--external",
        action="append",
        default=[],
        metavar="NODE[,NODE...]",
        help="do not start these nodes (or 'all'): they run elsewhere (auv-ftc node, e.g. one "
        "container each) and are waited for on the domain; discovery then as the environment "
        "says (ROS_AUTOMATIC_DISCOVERY_RANGE, ROS_STATIC_PEERS)",
    )
    sil.set_defaults(func=_cmd_sil)


def _add_node(sub: Any) -> None:
    """``auv-ftc node``."""
    node = sub.add_parser(
        "node",
        help="run one node of the graph with the parameters auv-ftc sil gives it",
        description="Run one node of the graph as auv-ftc sil would start it (the same scenario "
        "options give the same parameters file), for a graph spread over containers or "
        "machines: start each node with auv-ftc node and supervise them with auv-ftc sil "
        "--external all. The process becomes the node.",
    )
    # the contract's node names (the launcher, heavy to import, is not needed to parse)
    node.add_argument("node", choices=contract.NODES, help="which node")
    _add_run_options(node)
    node.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    node.add_argument("--namespace", default="", metavar="NAME", help="as auv-ftc sil's")
    node.add_argument(
        "--params-out", metavar="FILE", help="write the parameters file here (default: a temp file)"
    )
    node.set_defaults(func=_cmd_node)


def _add_execution(p: argparse.ArgumentParser, what: str) -> None:
    """``--workers``, ``--scheduler``, ``--resume`` and ``--engine``, the same in ``campaign``
    and ``scorecard``.
    """
    p.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="local worker processes (default: the cores)",
    )
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="compute the chunks on this Dask cluster instead",
    )
    p.add_argument("--resume", action="store_true", help=f"continue an interrupted {what}")
    p.add_argument(
        "--engine",
        choices=("auto", "batch", "scalar"),
        default="auto",
        help="batch: a chunk's runs at once (numpy); scalar: sim's loop",
    )


def _execution(args: argparse.Namespace) -> Execution:
    """The :class:`~auv_ftc_ros.apps.campaign.runner.Execution` of :func:`_add_execution`'s
    options.

    Raises:
        ScenarioError: ``--workers`` below 1.

    """
    from auv_ftc_ros.apps.campaign.runner import Execution

    if args.workers < 1:
        raise ScenarioError("--workers must be >= 1")
    return Execution(args.workers, args.scheduler, args.engine)


def _cmd_scorecard(args: argparse.Namespace) -> int:
    from auv_ftc_ros.apps.scorecard.battery import Battery
    from auv_ftc_ros.apps.scorecard.report import write_reports
    from auv_ftc_ros.apps.scorecard.run import run_scorecard

    execution = _execution(args)
    find_plugin(args.controller)
    laws = [args.controller]
    for name in _compare_list(args.compare):
        if name not in laws:
            laws.append(name)
    battery = Battery.load(args.battery)
    cells = [c.strip() for c in args.cells.split(",") if c.strip()] if args.cells else None
    tier = "quick" if args.quick else "full"
    suffix = "-quick" if args.quick else ""
    out = Path(args.out or f"results/scorecard/{args.controller}-{battery.name}{suffix}")
    command = shlex.join(["auv-ftc", "scorecard", *args.argv])
    card = run_scorecard(
        battery,
        laws,
        out,
        execution,
        tier=tier,
        cells=cells,
        extra_set=args.overrides,
        resume=args.resume,
        command=command,
    )
    write_reports(card, out)
    for law, t in card["totals"].items():
        print(
            f"scorecard {battery.name}{suffix} {law}: {t['pass']} pass, {t['fail']} fail, "
            f"{t['not run']} not run of {len(card['cells'])} cells"
        )
    print(f"scorecard: {out / 'report.html'} ({card['run']['wall_time_s']:.0f} s)")
    return 0


def _add_scorecard(sub: Any) -> None:
    """``auv-ftc scorecard``."""
    sc = sub.add_parser(
        "scorecard", help="judge a controller over a fixed, versioned battery (docs/scorecard.md)"
    )
    sc.add_argument("--controller", required=True, help="the law judged (an installed controller)")
    _add_compare(sc, "judge these laws beside it on the same draws (default: baseline)")
    sc.add_argument("--battery", default="v1", help="a packaged battery (v1) or a battery file")
    sc.add_argument("--quick", action="store_true", help="the quick tier: fewer, shorter runs")
    sc.add_argument("--cells", metavar="CELL[,CELL...]", help="only these cells (a partial card)")
    sc.add_argument(
        "--out", help="output directory (default: results/scorecard/CONTROLLER-BATTERY[-quick])"
    )
    _add_set(sc, "for the judged law's runs only (repeatable), e.g. its gains")
    _add_execution(sc, "scorecard")
    sc.set_defaults(func=_cmd_scorecard)


def _add_campaign(sub: Any) -> None:
    """``auv-ftc campaign``."""
    camp = sub.add_parser("campaign", help="many runs: drawn starts, parameters, faults")
    camp.add_argument("spec", help="campaign spec (YAML, docs/campaigns.md)")
    camp.add_argument("--out", required=True, help="output directory")
    _add_set(camp, "append to the spec's fixed set (repeatable), e.g. for an ablation")
    _add_vehicle(camp)
    camp.add_argument("--seed", type=int, help="replace the spec's seed")
    camp.add_argument(
        "--runs", type=int, help="only the first N runs (a quick look; the same draws as the full)"
    )
    _add_execution(camp, "campaign")
    _add_compare(camp, "the same draws for these controllers too (default: baseline)")
    camp.add_argument("--chunk-size", type=int, help="runs per chunk (default: the spec's, 128)")
    camp.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    camp.set_defaults(func=_cmd_campaign)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code (2 for a refused scenario or argument)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv[1:]  # after the command's name: what the scorecard records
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
