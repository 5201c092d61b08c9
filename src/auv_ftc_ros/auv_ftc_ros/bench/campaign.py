"""``auv-ftc bench campaign``: a campaign's throughput against the single-run loop, and where a
chunk's time, numpy calls and memory go (``--breakdown``).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from auv_ftc_ros.bench.common import scenario_of, stage
from auv_ftc_ros.builders.offline import build_all, run_offline


def bench_campaign(args: argparse.Namespace) -> int:
    """``auv-ftc bench campaign``: simulated seconds per wall second of a campaign of ``--runs``
    paper-scenario runs (batch engine, local pool) against the single-run loop of ``bench sim``,
    both measured in this invocation.
    """
    from auv_ftc_ros.apps.campaign.runner import Execution, run_campaign
    from auv_ftc_ros.apps.campaign.spec import CampaignSpec

    scenario = scenario_of(args)
    stage(f"bench campaign: the single-run loop, {args.repeat} x {scenario.duration:g} s")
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
    """Wall time spent, and numpy calls made (:mod:`auv_ftc_ros.bench.numpy_calls`, counted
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
        from auv_ftc_ros.bench.numpy_calls import COUNTER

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


def _timed_batch(
    scenarios: list[Any], wrap: Callable[[str, Any], Any], keep_error: bool = False
) -> Any:
    """The batch engine's run of ``scenarios`` (:func:`simulate_scenarios`' steps: built, stacked,
    simulated) with each stacked component replaced by ``wrap(name, component)``.
    """
    import dataclasses

    from auv_ftc_ros.apps.campaign.batch_engine import Batch, stack_parts
    from auv_ftc_ros.core.batch.loop import simulate_batch

    built = [build_all(s) for s in scenarios]
    parts = stack_parts(scenarios, built)
    parts.command.chain = wrap("actuator chain", parts.command.chain)
    parts = dataclasses.replace(
        parts,
        plant=wrap("plant", parts.plant),
        controller=wrap("controller", parts.controller),
        reference=wrap("reference", parts.reference),
    )
    first = scenarios[0]
    result = simulate_batch(parts, first.duration, first.control_period, keep_error=keep_error)
    return Batch(list(scenarios), built, result)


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
    batch = _timed_batch([run_scenario(spec, s) for s in sets], timer.wrap)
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
    of it counted (:mod:`auv_ftc_ros.bench.numpy_calls`), whose tracking errors must equal the
    ``plain`` run's (its error kept) to the bit, and the mean time a call (of ``period_ms``).
    """
    from auv_ftc_ros.apps.campaign.rows import run_scenario
    from auv_ftc_ros.bench.numpy_calls import count_arrays, counting_numpy

    timer = _ComponentTimer()

    def counted(name: str, component: Any) -> Any:
        count_arrays(component)
        return timer.wrap(name, component)

    with counting_numpy() as counter:
        batch = _timed_batch([run_scenario(spec, s) for s in sets], counted, keep_error=True)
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
