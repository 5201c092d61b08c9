"""The ``auv-ftc bench`` subcommands: their parser, and the dispatch to the wing's modules
(imported when a benchmark runs, so the CLI's start-up does not pay for them).
"""

from __future__ import annotations

import argparse
import importlib
import os
from collections.abc import Callable
from typing import Any


def run_bench(args: argparse.Namespace) -> int:
    """Run ``auv-ftc bench WHAT`` (``bench_WHAT`` of the module of that name; the recorder's is
    in :mod:`auv_ftc_ros.bench.sil`).
    """
    module = importlib.import_module(f"auv_ftc_ros.bench.{MODULES[args.what]}")
    code: int = getattr(module, f"bench_{args.what}")(args)
    return code


MODULES = {
    "sim": "sim",
    "sil": "sil",
    "recorder": "sil",
    "campaign": "campaign",
    "live": "live",
}


def add_bench_parser(sub: Any, add_run_options: Callable[[Any], None]) -> None:
    """``auv-ftc bench sim|sil|recorder|campaign`` under the CLI's subcommands ``sub``, each
    with the CLI's run options (``add_run_options``: scenario, controller, ``--set``, ...).
    """
    bench = sub.add_parser("bench", help="benchmarks (print numbers)")
    bench_sub = bench.add_subparsers(dest="what", required=True)
    bsim = bench_sub.add_parser("sim", help="real-time factor of the offline loop")
    add_run_options(bsim)
    bsim.add_argument("--repeat", type=int, default=3, help="number of runs (default 3)")
    bsim.add_argument(
        "--breakdown",
        action="store_true",
        help="also time each component alone (plant, controller, chain, ...) per control period",
    )
    bsim.set_defaults(func=run_bench)
    bsil = bench_sub.add_parser(
        "sil", help="lock-step real-time factor (and equivalence) or real-time loop latency"
    )
    add_run_options(bsil)
    bsil.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    bsil.add_argument(
        "--foxglove",
        action="store_true",
        help="the real-time factor without and with the live view and one connected client",
    )
    bsil.set_defaults(func=run_bench)
    brec = bench_sub.add_parser("recorder", help="recorder throughput: messages/s without loss")
    brec.add_argument(
        "--rate", type=float, default=2000.0, help="samples per second (default 2000)"
    )
    brec.add_argument("--topics", type=int, default=5, help="topics per sample, 1..5 (default 5)")
    brec.add_argument("--seconds", type=float, default=5.0, help="duration (default 5 s)")
    brec.set_defaults(func=run_bench)
    bcamp = bench_sub.add_parser(
        "campaign", help="campaign throughput against the single-run loop (simulated s / wall s)"
    )
    add_run_options(bcamp)
    bcamp.add_argument("--runs", type=int, default=256, help="runs (default 256)")
    bcamp.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    bcamp.add_argument("--chunk-size", type=int, default=128, help="runs per chunk (default 128)")
    bcamp.add_argument("--engine", choices=("auto", "batch", "scalar"), default="auto")
    bcamp.add_argument("--repeat", type=int, default=3, help="single-run loop runs (default 3)")
    bcamp.add_argument(
        "--breakdown",
        action="store_true",
        help="also time each component of one chunk per control period, count its numpy calls, "
        "and measure its memory per run",
    )
    bcamp.set_defaults(func=run_bench)
    blive = bench_sub.add_parser(
        "live",
        help="a graph with live parameter changes and participants joining and leaving beside it",
    )
    add_run_options(blive)
    blive.add_argument("--mode", choices=("lockstep", "realtime"), default="realtime")
    blive.add_argument("--cli", type=int, default=20, help="auv-ftc param set calls (default 20)")
    blive.add_argument(
        "--clients", type=int, default=20, help="rclpy parameter-client calls (default 20)"
    )
    blive.add_argument(
        "--join-period", type=float, default=5.0, help="s between visitors (default 5)"
    )
    blive.add_argument(
        "--span",
        type=float,
        default=60.0,
        help="lock-step: wall s the calls are spread over (default 60)",
    )
    blive.add_argument(
        "--transport",
        choices=("udp", "shm"),
        default="udp",
        help="the graph's DDS transport (AUV_FTC_DDS_TRANSPORT; default udp)",
    )
    blive.set_defaults(func=run_bench)
