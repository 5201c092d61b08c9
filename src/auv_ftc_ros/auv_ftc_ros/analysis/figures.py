"""The paper's Figures 1-7 from time series, one PNG each, with runs overlaid for comparison.

Each run is ``(label, series)`` with the signal names of ``timeseries.npz``. The fault time, when
given, is marked on every time plot.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from numpy.typing import NDArray

from auv_msgs_py.contract import CHANNELS

Series = Mapping[str, NDArray[np.float64]]
Run = tuple[str, Series]

FIGURES = (
    "fig1_trajectory.png",
    "fig2_positions.png",
    "fig3_position_errors.png",
    "fig4_velocities.png",
    "fig5_tau.png",
    "fig6_mu.png",
    "fig7_quantized_mu.png",
)
_STYLES = ("-", "--", "-.", ":")
# one colour per controller in every figure of the project (campaigns included)
CONTROLLER_COLORS = {"fxtnn": "tab:blue", "baseline": "tab:orange", "los_pid": "tab:green",
                     "open_loop": "tab:purple"}  # fmt: skip


Timeline = Sequence[Mapping[str, Any]]


def _mark(ax: Axes, fault_time: float | None, timeline: Timeline = ()) -> None:
    if fault_time is not None:
        ax.axvline(fault_time, color="0.4", lw=0.8, ls=":", label="fault")
    for i, ev in enumerate(timeline):
        ax.axvline(float(ev["t"]), color="tab:red", lw=0.6, ls="--", alpha=0.6,
                   label="fault timeline" if i == 0 else None)  # fmt: skip


def _time_panels(
    runs: Sequence[Run],
    panels: Sequence[tuple[str, str]],
    title: str,
    fault_time: float | None,
    path: Path,
    transform: dict[str, Callable[[Series], NDArray[np.float64]]] | None = None,
    timeline: Timeline = (),
) -> None:
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.2 * len(panels) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, (key, ylabel) in zip(axes, panels, strict=True):
        for i, (label, s) in enumerate(runs):
            y = transform[key](s) if transform and key in transform else s[key]
            ax.plot(s["t"], y, _STYLES[i % 4], lw=0.9, label=label)
        _mark(ax, fault_time, timeline)
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(
    runs: Sequence[Run],
    out_dir: Path,
    fault_time: float | None = None,
    timeline: Timeline = (),
) -> list[Path]:
    """Write Figures 1-7 of the paper into ``out_dir``; returns the paths.

    ``timeline`` (``{"t", "source", "what"}`` events, from a bag) is marked on every time plot.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / name for name in FIGURES]
    ref = runs[0][1]

    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    ax.plot(ref["x_d"], ref["y_d"], "k-", lw=1.6, alpha=0.35, label="reference")
    for i, (label, s) in enumerate(runs):
        ax.plot(s["x"], s["y"], _STYLES[i % 4], lw=0.9, label=label)
        ax.plot(s["x"][:1], s["y"][:1], "o", ms=4)
    ax.set_xlabel("x (m, ENU east)")
    ax.set_ylabel("y (m, ENU north)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title("Fig. 1: reference and actual trajectories")
    fig.tight_layout()
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)

    ref_runs: list[Run] = [("reference", {"t": ref["t"], "x": ref["x_d"], "y": ref["y_d"]})]
    _time_panels(
        ref_runs + [(label, s) for label, s in runs],
        (("x", "x (m)"), ("y", "y (m)")),
        "Fig. 2: reference and actual positions",
        fault_time,
        paths[1],
        timeline=timeline,
    )
    _time_panels(
        runs,
        (("ex", "x1 - x_d (m)"), ("ey", "y1 - y_d (m)")),
        "Fig. 3: position tracking errors (hand position, eq. (8))",
        fault_time,
        paths[2],
        {"ex": lambda s: s["x1"] - s["x_d"], "ey": lambda s: s["y1"] - s["y_d"]},
        timeline,
    )
    _time_panels(
        runs,
        (("u", "u (m/s)"), ("v", "v (m/s)"), ("r", "r (rad/s)")),
        "Fig. 4: velocities",
        fault_time,
        paths[3],
        timeline=timeline,
    )
    _time_panels(
        runs,
        (("tau_u", "tau_u (N)"), ("tau_r", "tau_r (N m)")),
        "Fig. 5: control inputs applied to the plant",
        fault_time,
        paths[4],
        timeline=timeline,
    )
    _time_panels(
        runs,
        (("mu_u", "mu_u (N)"), ("mu_r", "mu_r (N m)")),
        "Fig. 6: signals to be quantized",
        fault_time,
        paths[5],
        timeline=timeline,
    )
    _time_panels(
        runs,
        (("q_u", "Q(mu_u) (N)"), ("q_r", "Q(mu_r) (N m)")),
        "Fig. 7: quantized signals",
        fault_time,
        paths[6],
        timeline=timeline,
    )
    return paths


def write_link_traffic(
    traffic: Mapping[str, NDArray[np.float64]], path: Path, timeline: Timeline = ()
) -> Path:
    """Messages and bytes per simulated second on the quantized link, and quantizer switches."""
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    t = traffic["t"]
    axes[0].step(t, traffic["messages"], where="post")
    axes[0].set_ylabel("mu messages / s")
    axes[1].step(t, traffic["bytes"] / 1000.0, where="post")
    axes[1].set_ylabel("kB / s")
    for ch in CHANNELS:
        if f"switches_{ch}" in traffic:
            axes[2].step(t, traffic[f"switches_{ch}"], where="post", label=f"Q(mu_{ch})")
    axes[2].set_ylabel("switches / s")
    axes[2].legend(fontsize=8)
    for key, label in (("link_lost", "lost (link model)"), ("link_late", "late (link model)")):
        if key in traffic:
            axes[3].step(t, traffic[key], where="post", label=label)
    axes[3].set_ylabel("commands / s")
    axes[3].legend(fontsize=8)
    axes[3].set_xlabel("t (s, simulated)")
    for ax in axes:
        _mark(ax, None, timeline)
        ax.grid(True, lw=0.3)
    fig.suptitle("Link traffic on /auv/control/mu (controller -> actuator channel)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
