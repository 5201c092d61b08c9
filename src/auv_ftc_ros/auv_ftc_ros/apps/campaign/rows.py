"""One row of ``runs.csv``: what a run was (its draws and ``set``) and what it did (its metrics,
flattened), shared by both engines.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from auv_ftc_ros.apps.campaign.spec import CampaignSpec
from auv_ftc_ros.builders.offline import configure
from auv_ftc_ros.builders.scenario import Scenario

WALL_CLOCK_KEYS = ("wall_time_s", "real_time_factor")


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


def converged(row: Mapping[str, Any], tol: float) -> bool:
    """Not refused, not diverged, and the error within ``tol`` over the whole window."""
    err = row.get("window_error_max_m")
    return not row.get("refused") and not row.get("diverged") and err is not None and err <= tol


def new_row(run: int, chunk: int, draws: Mapping[str, Any], sets: list[str]) -> dict[str, Any]:
    """A row before its run: ids, draws and ``set`` (``converged`` false until shown)."""
    return {"run": run, "chunk": chunk, **draws, "set": sets, "converged": False, "refused": ""}
