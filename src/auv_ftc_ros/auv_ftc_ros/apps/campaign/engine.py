"""One chunk of a campaign: its runs simulated, each turned into one row of ``runs.csv``.

Two engines compute the same rows. ``scalar``: each run through ``auv-ftc sim``'s own loop
(:func:`auv_ftc_ros.builders.offline.run_offline`), one after the other. ``batch``: every run of the
chunk advanced at once with numpy arrays over the run axis (:mod:`auv_ftc_ros.core.batch`), no time
series kept. ``auto`` takes ``batch`` when the chunk's scenario is one it covers, else ``scalar``.
A chunk function is a plain function of picklable arguments, so a process pool or a Dask worker
can run it.
"""

from __future__ import annotations

import math
import signal
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_ftc_ros.apps.campaign.batch_engine import batch_chunk, unsupported_spec
from auv_ftc_ros.apps.campaign.rows import (
    converged,
    flatten_metrics,
    keep_error_series,
    new_row,
    run_scenario,
)
from auv_ftc_ros.apps.campaign.spec import CampaignSpec
from auv_ftc_ros.builders.offline import run_offline
from auv_ftc_ros.core.metrics import MetricsAccumulator, tracking_error
from auv_msgs_py.params import ScenarioError

ENGINES = ("auto", "batch", "scalar")


def scalar_chunk(spec_doc: Mapping[str, Any], chunk: int, runs: list[int]) -> list[dict[str, Any]]:
    """The rows of ``runs`` computed one run at a time with the offline loop."""
    spec = CampaignSpec.from_dict(spec_doc)
    base = spec.base_scenario()
    window, tol = spec.window, spec.converge_tol
    rows, simulated, errors = [], [], []
    for run in runs:
        draws = spec.draws(run)
        sets = spec.overrides(draws, base)
        row = new_row(run, chunk, draws, sets)
        try:
            result = run_offline(run_scenario(spec, sets))
        except ScenarioError as exc:
            row["refused"] = str(exc)
            rows.append(row)
            continue
        s = result.result.series
        acc = MetricsAccumulator(1, math.inf, window, tol)
        col = {k: s[k][:, None] for k in ("u", "r", "tau_u", "tau_r")}
        err = tracking_error(s)
        acc.update(s["t"], err[:, None], col["u"], col["r"], col["tau_u"], col["tau_r"])
        row.update(flatten_metrics(result.metrics))
        row.update(acc.convergence(0))
        row["converged"] = converged(row, tol)
        rows.append(row)
        simulated.append(row)
        errors.append((s["t"], err))
    keep_error_series(simulated, errors.__getitem__)
    return rows


def run_chunk(
    spec_doc: Mapping[str, Any], chunk: int, runs: list[int], engine: str = "auto"
) -> list[dict[str, Any]]:
    """The rows of one chunk (a pool or Dask task).

    Raises:
        ValueError: for an unknown engine, or ``batch`` on a scenario it does not cover.

    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if engine != "scalar":
        spec = CampaignSpec.from_dict(spec_doc)
        why = unsupported_spec(spec)
        if why is None:
            rows: list[dict[str, Any]] = batch_chunk(spec, chunk, runs)
            return rows
        if engine == "batch":
            raise ValueError(f"the batch engine does not cover this scenario: {why}")
    return scalar_chunk(spec_doc, chunk, runs)


def ignore_sigint() -> None:
    """Pool workers leave Ctrl-C to the parent, which stops them (SIGTERM: they end at once)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def rerun_errors(
    spec: CampaignSpec, sets: Sequence[list[str]], workers: int = 1
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Time and tracking error of runs re-run for a figure (the worst runs'), each given by its
    ``set``, with ``auv-ftc sim``'s loop, on up to ``workers`` processes. (A batch of ten runs
    is no faster than ten single runs: numpy's cost per call, not the arithmetic, bounds it.)
    """
    doc = spec.document
    if workers <= 1 or len(sets) <= 1:
        return [_rerun_error(doc, s) for s in sets]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(
        max_workers=min(workers, len(sets)), initializer=ignore_sigint
    ) as pool:
        return list(pool.map(_rerun_error, [doc] * len(sets), sets))


def _rerun_error(spec_doc: Mapping[str, Any], sets: list[str]) -> tuple[np.ndarray, np.ndarray]:
    spec = CampaignSpec.from_dict(spec_doc)
    series = run_offline(run_scenario(spec, sets)).result.series
    return series["t"], tracking_error(series)
