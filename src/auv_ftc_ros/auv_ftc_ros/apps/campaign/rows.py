"""One row of ``runs.csv``: what a run was (its draws and ``set``) and what it did (its metrics,
flattened), shared by both engines.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from auv_ftc_ros.apps.campaign.spec import CampaignSpec
from auv_ftc_ros.builders.offline import configure
from auv_ftc_ros.builders.scenario import Scenario

WALL_CLOCK_KEYS = ("wall_time_s", "real_time_factor")
WORST_RUNS = 10  # the summary's and the figure's worst runs
# a row's key for the error series its chunk kept (not a column: saved beside the chunk)
ERROR_SERIES = "_error_series"


def flatten_metrics(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """``metrics.json`` keys as ``runs.csv`` columns: nested keys joined with ``.``
    (``quantizer_switches.u``), ranges as ``_min`` / ``_max``, the wall-clock keys left out.
    """
    out: dict[str, Any] = {}
    for key, value in metrics.items():
        if key in WALL_CLOCK_KEYS:
            continue
        if isinstance(value, Mapping):
            out.update({f"{key}.{k}": v for k, v in value.items()})
        elif key.endswith("_range"):
            lo, hi = value if value is not None else (None, None)
            out[f"{key}_min"], out[f"{key}_max"] = lo, hi
        else:
            out[key] = value
    return out


def run_scenario(spec: CampaignSpec, sets: list[str]) -> Scenario:
    """The scenario of one run: the spec's scenario, controller, variant and duration with the
    run's ``--set`` list (what ``auv-ftc sim`` would build from the same arguments).
    """
    return configure(spec.loaded_scenario(), spec.controller, spec.variant, spec.duration, sets)


def window_error(row: Mapping[str, Any]) -> float:
    """The largest error in the convergence window (a run that never reached it: ``inf``)."""
    err = row.get("window_error_max_m")
    return math.inf if err is None else float(err)


def worst_indices(rows: Sequence[Mapping[str, Any]]) -> list[int]:
    """The indices of the :data:`WORST_RUNS` rows with the largest window error (refused runs
    left out), in ``rows``' order among equals: the campaign's worst runs are among its
    chunks' worst.
    """
    ranked = sorted(
        (i for i, r in enumerate(rows) if not r.get("refused")),
        key=lambda i: window_error(rows[i]),
        reverse=True,
    )
    return ranked[:WORST_RUNS]


def keep_error_series(
    rows: Sequence[dict[str, Any]], series: Callable[[int], tuple[Any, Any]]
) -> None:
    """Attach ``series(i)`` (time, tracking error) to the chunk's worst rows (row ``i`` of
    ``rows``): the worst runs' figure needs no re-run of them.
    """
    for i in worst_indices(rows):
        rows[i][ERROR_SERIES] = series(i)


def converged(row: Mapping[str, Any], tol: float) -> bool:
    """Not refused, not diverged, and the error within ``tol`` over the whole window."""
    return not row.get("refused") and not row.get("diverged") and window_error(row) <= tol


def new_row(run: int, chunk: int, draws: Mapping[str, Any], sets: list[str]) -> dict[str, Any]:
    """A row before its run: ids, draws and ``set`` (``converged`` false until shown)."""
    return {"run": run, "chunk": chunk, **draws, "set": sets, "converged": False, "refused": ""}
