"""A campaign's figures, from its rows (and, for the worst runs, their re-run time series)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt
import numpy as np

from auv_ftc_ros.apps.analysis.figures import color_for
from auv_ftc_ros.apps.campaign.engine import rerun_errors
from auv_ftc_ros.apps.campaign.spec import CampaignSpec
from auv_ftc_ros.builders.scenario import build_trajectory
from auv_msgs_py.yaml_io import load_value

Row = Mapping[str, Any]
OUTCOME_COLORS = {
    "converged": "tab:green",
    "not converged": "tab:orange",
    "diverged": "tab:red",
    "refused": "0.6",
}


def outcome(row: Row) -> str:
    """``converged``, ``not converged``, ``diverged`` or ``refused``."""
    if row.get("refused"):
        return "refused"
    if row.get("diverged"):
        return "diverged"
    return "converged" if row.get("converged") else "not converged"


def initial_state(row: Row) -> list[float] | None:
    """The run's ``plant.initial_state`` from its ``set`` list (``None`` if it has none)."""
    for item in row["set"]:
        if item.startswith("plant.initial_state="):
            value: list[float] = load_value(item.partition("=")[2])
            return value
    return None


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def settle_vs_distance(
    runs: Mapping[str, Sequence[Row]], horizon: float, path: Path, key: str = "settle_time_s"
) -> Path:
    """Settle time against the initial distance (log x), one colour per controller; a run that
    did not converge is a cross at the top.
    """
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for i, (label, rows) in enumerate(runs.items()):
        color = color_for(label, i)
        d = np.array([r.get("start_offset.distance", math.nan) for r in rows], dtype=float)
        ok = np.array([bool(r.get("converged")) and r.get(key) is not None for r in rows])
        st = np.array([r.get(key) if r.get(key) is not None else math.nan for r in rows], float)
        ax.scatter(
            d[ok],
            st[ok],
            s=9,
            color=color,
            alpha=0.7,
            label=f"{label}: converged {ok.sum()}/{len(rows)}",
        )
        if (~ok).any():
            ax.scatter(
                d[~ok],
                np.full((~ok).sum(), horizon),
                marker="x",
                s=22,
                color=color,
                label=f"{label}: not converged (drawn at the horizon)",
            )
    ax.set_xscale("log")
    ax.set_xlabel("initial distance of the scored point from eta_d(0) (m)")
    ax.set_ylabel(key.replace("_s", " (s)").replace("_", " "))
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("Settle time against the initial distance")
    return _save(fig, path)


def convergence_map(spec: CampaignSpec, rows: Sequence[Row], path: Path) -> Path:
    """The starting poses (scored point, heading arrow) coloured by outcome, over the path."""
    base = spec.base_scenario()
    traj = build_trajectory(base.params("reference"))
    ts = np.linspace(0.0, base.duration, 800)
    ref = np.array([traj.sample(float(t)).pos for t in ts])
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    ax.plot(ref[:, 0], ref[:, 1], "k-", lw=0.8, alpha=0.5, label="reference path")
    p0 = traj.sample(0.0).pos
    ax.plot([p0[0]], [p0[1]], "k*", ms=10, label="eta_d(0)")
    l = base.hand_offset
    for name, color in OUTCOME_COLORS.items():
        starts = [s for s in (initial_state(r) for r in rows if outcome(r) == name) if s]
        if not starts:
            continue
        x = np.array([s[0] + l * math.cos(s[2]) for s in starts])
        y = np.array([s[1] + l * math.sin(s[2]) for s in starts])
        psi = np.array([s[2] for s in starts])
        ax.quiver(
            x,
            y,
            np.cos(psi),
            np.sin(psi),
            color=color,
            scale=40,
            width=0.003,
            label=f"{name} ({len(starts)})",
        )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m, ENU east)")
    ax.set_ylabel("y (m, ENU north)")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("Starting poses (arrow: heading) by outcome")
    return _save(fig, path)


def histograms(rows: Sequence[Row], path: Path) -> Path:
    """Settle time, peak yaw rate and the surge command's chatter over the converged runs."""
    ok = [r for r in rows if r.get("converged")]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for ax, key, label in (
        (axes[0], "settle_time_s", "settle time (s)"),
        (axes[1], "peak_yaw_rate_rad_s", "peak |r| (rad/s)"),
        (axes[2], "mu_total_variation_per_s.u", "total variation of mu_u after 20 s (N/s)"),
    ):
        vals = [r[key] for r in ok if r.get(key) is not None]
        if vals:
            ax.hist(vals, bins=min(40, max(5, len(vals) // 10)), color="tab:blue", alpha=0.8)
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.grid(True, lw=0.3)
    fig.suptitle(f"Converged runs ({len(ok)} of {len(rows)})")
    return _save(fig, path)


def worst_runs(
    spec: CampaignSpec,
    summary: Mapping[str, Any],
    path: Path,
    workers: int = 1,
    kept: Mapping[int, tuple[np.ndarray, np.ndarray]] | None = None,
) -> Path:
    """The error against time of the ten worst runs: the series their chunks kept, or each
    run re-run alone with its ``set`` (on up to ``workers`` processes) where none was kept.
    """
    fig, ax = plt.subplots(figsize=(8, 4.5))
    w0, w1 = spec.window
    worst = summary["worst"]
    kept = kept or {}
    missing = [w for w in worst if w["run"] not in kept]
    rerun = dict(
        zip(
            [w["run"] for w in missing],
            rerun_errors(spec, [w["set"] for w in missing], workers),
            strict=True,
        )
    )
    for i, w in enumerate(worst):
        t, err = kept[w["run"]] if w["run"] in kept else rerun[w["run"]]
        ax.semilogy(
            t,
            np.maximum(err, 1e-4),
            lw=0.8,
            color=f"C{i % 10}",
            label=f"run {w['run']}",
        )
    ax.axvspan(w0, w1, color="0.85", label="convergence window")
    ax.axhline(spec.converge_tol, color="k", ls="--", lw=0.8, label="converge_tol")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("error of the scored point (m)")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7, ncol=2, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("The ten runs with the largest error in the window")
    return _save(fig, path)


def write_campaign_figures(
    spec: CampaignSpec,
    rows: Sequence[Row],
    summary: Mapping[str, Any],
    out: Path,
    workers: int = 1,
    kept: Mapping[int, tuple[np.ndarray, np.ndarray]] | None = None,
) -> list[Path]:
    """Every figure of one campaign into ``out`` (``kept``: the error series the chunks kept,
    by run; the other worst runs are re-run on up to ``workers`` processes).
    """
    out.mkdir(parents=True, exist_ok=True)
    label = spec.controller or str(spec.base_scenario().params("controller").get("type"))
    paths = [
        convergence_map(spec, rows, out / "convergence_map.png"),
        histograms(rows, out / "histograms.png"),
        worst_runs(spec, summary, out / "worst_runs.png", workers, kept),
    ]
    if any("start_offset.distance" in r for r in rows):
        horizon = spec.base_scenario().duration
        paths.append(settle_vs_distance({label: rows}, horizon, out / "settle_vs_distance.png"))
    return paths
