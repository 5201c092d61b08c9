"""The ``batch`` engine: every run of a chunk configured by the scenario builders (exactly as
``auv-ftc sim`` configures it), then simulated at once by :mod:`auv_ftc_ros.core.batch`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from auv_ftc_ros.apps.campaign.rows import (
    converged,
    flatten_metrics,
    keep_error_series,
    new_row,
    run_scenario,
)
from auv_ftc_ros.apps.campaign.spec import CampaignSpec
from auv_ftc_ros.builders.offline import Parts, build_all, metrics_record
from auv_ftc_ros.builders.scenario import Scenario
from auv_ftc_ros.core.batch.chain import BatchChain
from auv_ftc_ros.core.batch.command_path import BatchCommandPath
from auv_ftc_ros.core.batch.controllers import batch_controller
from auv_ftc_ros.core.batch.loop import BatchParts, BatchResult, simulate_batch
from auv_ftc_ros.core.batch.reference import BatchReference
from auv_ftc_ros.core.controllers.plugin import PluginBatch, PluginController
from auv_msgs_py.contract import CHANNELS
from auv_msgs_py.params import ScenarioError
from auv_plant_sim.batch import BatchPlant


def unsupported_spec(spec: CampaignSpec) -> str | None:
    """Why the batch engine cannot run ``spec``'s runs (``None``: it can). The runs of a batch
    share their vehicle (its structure) and its actuators' faults, so a campaign that draws them
    per run goes to the scalar engine; its coefficients' scales may differ run by run.
    """
    for entry in spec.entries:
        if entry.column == "plant.vehicle" or entry.column.startswith("plant.actuator."):
            return f"{entry.column} is drawn per run, and the runs of a batch share it"
    return unsupported(spec.base_scenario())


def unsupported(scenario: Scenario) -> str | None:
    """Why the batch engine cannot run ``scenario`` (``None``: it can)."""
    try:
        parts = build_all(scenario)
    except ScenarioError as exc:
        return f"the scenario is refused: {exc}"
    for what, build in (
        ("controller", lambda: batch_controller([parts.controller])),
        ("actuator chain", lambda: BatchChain([parts.command.chain])),
        ("reference", lambda: BatchReference([parts.trajectory])),
        ("plant", lambda: BatchPlant([parts.plant])),
    ):
        try:
            build()
        except ValueError as exc:
            return f"{what}: {exc}"
    if isinstance(parts.controller, PluginController):
        why = PluginBatch.probe(parts.controller)
        if why is not None:
            return f"controller: {why}"
    return None


@dataclass
class Batch:
    """The runs of one batch: their scenarios, parts and what the simulation gave."""

    scenarios: list[Scenario]
    parts: list[Parts]
    result: BatchResult


def stack_parts(scenarios: Sequence[Scenario], parts: Sequence[Parts]) -> BatchParts:
    """The batch form of the runs' parts (each run's objects, stacked).

    Raises:
        ValueError: runs that cannot share a batch (duration, control period, kinds).

    """
    durations = {s.duration for s in scenarios}
    periods = {s.control_period for s in scenarios}
    if len(durations) != 1 or len(periods) != 1:
        raise ValueError("the runs of a batch share duration and control period")
    return BatchParts(
        plant=BatchPlant([p.plant for p in parts]),
        controller=batch_controller([p.controller for p in parts]),
        reference=BatchReference([p.trajectory for p in parts]),
        command=BatchCommandPath([p.command for p in parts], periods.pop()),
        hand_offset=np.array([p.hand_offset for p in parts]),
        fault_time=np.array([math.inf if p.fault_time is None else p.fault_time for p in parts]),
    )


def simulate_scenarios(
    scenarios: Sequence[Scenario],
    window: tuple[float, float] | None = None,
    tol: float | None = None,
    record: bool = False,
    keep_error: bool = False,
    parts: Sequence[Parts] | None = None,
) -> Batch:
    """Simulate valid scenarios (same structure: duration, Ts, dt, kinds) as one batch.

    Args:
        scenarios: the runs.
        window: the convergence window (s) for the metrics.
        tol: the convergence tolerance (m).
        record: keep every run's full time series.
        keep_error: keep every run's tracking error per sample.
        parts: the runs' parts when the caller built them already (each run is built once).

    Raises:
        ScenarioError: a scenario the builders refuse.
        ValueError: scenarios that cannot share a batch.

    """
    built = [build_all(s) for s in scenarios] if parts is None else list(parts)
    scenario = scenarios[0]
    result = simulate_batch(
        stack_parts(scenarios, built),
        scenario.duration,
        scenario.control_period,
        window=window,
        tol=tol,
        record=record,
        keep_error=keep_error,
    )
    return Batch(list(scenarios), built, result)


def run_metrics(batch: Batch, i: int) -> dict[str, Any]:
    """``metrics.json`` of run ``i`` of a batch (what ``auv-ftc sim`` writes for it)."""
    scn, part, res = batch.scenarios[i], batch.parts[i], batch.result
    cp = scn.params("controller")
    switches = {ch: int(res.switches[j, i]) for j, ch in enumerate(CHANNELS)}
    m = metrics_record(
        scenario=scn.name,
        controller=str(cp.get("type")),
        variant=str(cp.get("variant")),
        duration_s=scn.duration,
        control_period_s=res.control_period_s,
        fault_time=part.fault_time,
        samples=int(res.samples[i]),
        signal_metrics=res.metrics.result(i, switches),
        diverged_at_s=res.diverged_at_s[i],
        divergence_reason=res.reasons[i],
        wall_time_s=res.wall_time_s / len(batch.scenarios),
    )
    m["plant_dt_s"] = part.plant.dt
    return m


def batch_chunk(spec: CampaignSpec, chunk: int, runs: list[int]) -> list[dict[str, Any]]:
    """The rows of one chunk, its valid runs simulated as one batch."""
    base = spec.base_scenario()
    rows, valid, scenarios, parts = [], [], [], []
    for run in runs:
        draws = spec.draws(run)
        sets = spec.overrides(draws, base)
        row = new_row(run, chunk, draws, sets)
        rows.append(row)
        try:
            scn = run_scenario(spec, sets)
            part = build_all(scn)
        except ScenarioError as exc:
            row["refused"] = str(exc)
            continue
        valid.append(row)
        scenarios.append(scn)
        parts.append(part)
    if scenarios:
        batch = simulate_scenarios(
            scenarios, spec.window, spec.converge_tol, keep_error=True, parts=parts
        )
        for i, row in enumerate(valid):
            row.update(flatten_metrics(run_metrics(batch, i)))
            row.update(batch.result.metrics.convergence(i))
            row["converged"] = converged(row, spec.converge_tol)
        keep_error_series(valid, batch.result.error_series)
    return rows
