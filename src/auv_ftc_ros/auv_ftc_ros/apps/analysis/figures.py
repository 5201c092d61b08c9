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

from auv_ftc_ros.core.metrics import TRANSIENT_END_S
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
CONTROLLER_COLORS = {
    "fxtnn": "tab:blue",
    "baseline": "tab:orange",
    "los_pid": "tab:green",
    "open_loop": "tab:purple",
}


Timeline = Sequence[Mapping[str, Any]]
# drawn last and dashed: on top of the traces, which still show through it
REFERENCE_STYLE: dict[str, Any] = {
    "color": "black",
    "lw": 0.9,
    "ls": (0, (4, 2)),
    "alpha": 0.85,
    "zorder": 5,
}


def color_for(label: str, index: int = 0) -> str:
    """The controller's colour (the label starts with its name: ``baseline``, ``fxtnn/...``);
    matplotlib's cycle by ``index`` for anything else.
    """
    for name, color in CONTROLLER_COLORS.items():
        if label.startswith(name):
            return color
    return f"C{index % 10}"


def divergence_note(label: str, metrics: Mapping[str, Any]) -> str | None:
    """``LABEL diverged at t = ... s: REASON`` for a diverged run (printed on its figures)."""
    if not metrics.get("diverged"):
        return None
    t = metrics.get("diverged_at_s")
    at = f"t = {t:.3f} s" if isinstance(t, float) else "an unknown time"
    return f"{label} diverged at {at}: {metrics.get('divergence_reason') or 'no reason recorded'}"


def _mark(ax: Axes, fault_time: float | None, timeline: Timeline = (), names: bool = False) -> None:
    """The fault time and the injected events; ``names`` writes each event's text beside it."""
    if fault_time is not None:
        ax.axvline(fault_time, color="0.4", lw=0.8, ls=":", label="fault")
    for i, ev in enumerate(timeline):
        t = float(ev["t"])
        ax.axvline(
            t,
            color="tab:red",
            lw=0.6,
            ls="--",
            alpha=0.6,
            label="fault timeline (from the bag)" if i == 0 else None,
        )
        if names:
            what = str(ev.get("what", ""))
            what = what if len(what) <= 36 else what[:35] + "..."  # the full text: the timeline
            ax.annotate(
                what,
                (t, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(2, -2),
                textcoords="offset points",
                rotation=90,
                va="top",
                fontsize=6,
                color="tab:red",
            )


def _finish(fig: Any, path: Path, title: str, notes: Sequence[str], ncol: int) -> None:
    """Title, one legend below the axes (outside the data), notes in red, save."""
    fig.suptitle(title)
    handles: dict[str, Any] = {}
    for ax in fig.axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    if handles:
        fig.legend(
            handles.values(),
            handles.keys(),
            loc="outside lower center",
            ncol=min(ncol, len(handles)),
            fontsize=8,
            frameon=False,
        )
    if notes:
        fig.text(
            0.5,
            0.5,
            "\n".join(notes),
            ha="center",
            va="center",
            fontsize=9,
            color="tab:red",
            wrap=True,
            bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "tab:red"},
        )
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _zoom_steady(ax: Axes, t: NDArray[np.float64], y: NDArray[np.float64]) -> None:
    """Y limits from the signal after the transient (the metrics' window), padded."""
    steady = y[t >= TRANSIENT_END_S]
    steady = steady[np.isfinite(steady)]
    if steady.size:
        lo, hi = np.percentile(steady, [0.5, 99.5])
        pad = 0.1 * (hi - lo) or 1.0
        ax.set_ylim(lo - pad, hi + pad)


def _time_panels(
    runs: Sequence[Run],
    panels: Sequence[tuple[str, str]],
    title: str,
    fault_time: float | None,
    path: Path,
    transform: dict[str, Callable[[Series], NDArray[np.float64]]] | None = None,
    timeline: Timeline = (),
    notes: Sequence[str] = (),
    own_scale: bool = False,
) -> None:
    """One panel per signal, runs overlaid; with ``own_scale`` and more than one run, a panel
    below each with the first run alone, at its own scale (a chattering baseline would swamp it).
    """
    rows = [(key, ylabel, runs) for key, ylabel in panels]
    if own_scale and len(runs) > 1:
        alone = f"\n{runs[0][0]} alone,\nzoomed to t >= {TRANSIENT_END_S:g} s"
        rows = [
            r
            for key, ylabel in panels
            for r in ((key, ylabel, runs), (key, ylabel + alone, runs[:1]))
        ]
    fig, axes = plt.subplots(
        len(rows), 1, figsize=(8, 2.0 * len(rows) + 1.2), sharex=True, layout="constrained"
    )
    axes = np.atleast_1d(axes)
    for row, (ax, (key, ylabel, shown)) in enumerate(zip(axes, rows, strict=True)):
        for i, (label, s) in enumerate(shown):
            y = transform[key](s) if transform and key in transform else s[key]
            if label == "reference":
                ax.plot(s["t"], y, label=label, **REFERENCE_STYLE)
            else:
                ax.plot(
                    s["t"],
                    y,
                    _STYLES[i % 4],
                    lw=0.9,
                    color=color_for(label, i),
                    label=label,
                    zorder=3 if i == 0 else 2,
                )
        if len(shown) < len(runs):
            _zoom_steady(ax, shown[0][1]["t"], y)
        _mark(ax, fault_time, timeline, names=row == 0)
        ax.set_ylabel(ylabel, fontsize=8 if "\n" in ylabel else None)
        ax.grid(True, lw=0.3)
    axes[-1].set_xlabel("t (s)")
    _finish(fig, path, title, notes, ncol=len(runs) + 2)


def write_figures(
    runs: Sequence[Run],
    out_dir: Path,
    fault_time: float | None = None,
    timeline: Timeline = (),
    notes: Sequence[str] = (),
) -> list[Path]:
    """Write Figures 1-7 of the paper into ``out_dir``; returns the paths.

    Each controller has its colour (:data:`CONTROLLER_COLORS`) in every figure; the reference is
    drawn on top, dashed. ``timeline`` (``{"t", "source", "what"}`` events, from a bag) is marked
    on every time plot and named on the first panel; ``notes`` (e.g. :func:`divergence_note`)
    are printed on every figure, so an empty plot says why it is empty.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / name for name in FIGURES]
    ref = runs[0][1]

    fig, ax = plt.subplots(figsize=(6.5, 7.2), layout="constrained")
    for i, (label, s) in enumerate(runs):
        color = color_for(label, i)
        ax.plot(s["x"], s["y"], _STYLES[i % 4], lw=1.0, color=color, label=label)
        ax.plot(s["x"][:1], s["y"][:1], "o", ms=5, color=color)
    ax.plot(ref["x_d"], ref["y_d"], label="reference", **REFERENCE_STYLE)
    if len(ref["x"]):
        ax.annotate(
            "start",
            (float(ref["x"][0]), float(ref["y"][0])),
            xytext=(6, -10),
            textcoords="offset points",
            fontsize=8,
        )
        ax.plot(
            ref["x_d"][:1],
            ref["y_d"][:1],
            "s",
            ms=5,
            color="black",
            zorder=6,
            label="reference at t = 0",
        )
    ax.set_xlabel("x (m, ENU east)")
    ax.set_ylabel("y (m, ENU north)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, lw=0.3)
    _finish(fig, paths[0], "Fig. 1: reference and actual trajectories", notes, ncol=2)

    ref_runs: list[Run] = [("reference", {"t": ref["t"], "x": ref["x_d"], "y": ref["y_d"]})]
    title = "Fig. 2: reference and actual positions"
    _time_panels(
        [*runs, *ref_runs],
        (("x", "x (m)"), ("y", "y (m)")),
        title,
        fault_time,
        paths[1],
        timeline=timeline,
        notes=notes,
    )
    _time_panels(
        runs,
        (("ex", "x1 - x_d (m)"), ("ey", "y1 - y_d (m)")),
        "Fig. 3: position tracking errors (hand position, eq. (8))",
        fault_time,
        paths[2],
        {"ex": lambda s: s["x1"] - s["x_d"], "ey": lambda s: s["y1"] - s["y_d"]},
        timeline=timeline,
        notes=notes,
    )
    velocities = (("u", "u (m/s)"), ("v", "v (m/s)"), ("r", "r (rad/s)"))
    _time_panels(
        runs, velocities, "Fig. 4: velocities", fault_time, paths[3], timeline=timeline, notes=notes
    )
    for path, panels, title in (
        (
            paths[4],
            (("tau_u", "tau_u (N)"), ("tau_r", "tau_r (N m)")),
            "Fig. 5: control inputs applied to the plant",
        ),
        (
            paths[5],
            (("mu_u", "mu_u (N)"), ("mu_r", "mu_r (N m)")),
            "Fig. 6: signals to be quantized",
        ),
        (paths[6], (("q_u", "Q(mu_u) (N)"), ("q_r", "Q(mu_r) (N m)")), "Fig. 7: quantized signals"),
    ):
        _time_panels(
            runs, panels, title, fault_time, path, own_scale=True, timeline=timeline, notes=notes
        )
    return paths


def write_link_traffic(
    traffic: Mapping[str, NDArray[np.float64]], path: Path, timeline: Timeline = ()
) -> Path:
    """Messages and bytes per simulated second on the quantized link, and quantizer switches."""
    fig, axes = plt.subplots(4, 1, figsize=(8, 9.5), sharex=True, layout="constrained")
    t = traffic["t"]
    axes[0].step(t, traffic["messages"], where="post", color="black")
    axes[0].set_ylabel("mu messages / s")
    axes[1].step(t, traffic["bytes"] / 1000.0, where="post", color="black")
    axes[1].set_ylabel("kB / s")
    for ch in CHANNELS:
        if f"switches_{ch}" in traffic:
            axes[2].step(
                t,
                traffic[f"switches_{ch}"],
                where="post",
                label=f"Q(mu_{ch}) switches",
                color={"u": "tab:blue", "r": "tab:cyan"}[ch],
            )
    axes[2].set_ylabel("switches / s")
    for key, label, color in (
        ("link_lost", "lost (link model)", "tab:red"),
        ("link_late", "late (link model)", "tab:purple"),
    ):
        if key in traffic:
            axes[3].step(t, traffic[key], where="post", label=label, color=color)
    axes[3].set_ylabel("commands / s")
    axes[3].set_xlabel("t (s, simulated; whole seconds only)")
    for i, ax in enumerate(axes):
        _mark(ax, None, timeline, names=i == 0)
        ax.grid(True, lw=0.3)
    _finish(fig, path, "Link traffic on /auv/control/mu (controller -> actuator channel)", (), 3)
    return path
