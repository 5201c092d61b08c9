r"""The fixed-time section of docs/controller.md: settle time against the initial distance.

Run from the repository root after the campaign (about 10 min on 2 cores)::

    .venv/bin/auv-ftc campaign src/auv_ftc_ros/campaigns/fixed_time.yaml \\
        --out results/fixed_time --compare baseline,los_pid
    .venv/bin/python docs/fixed_time.py results/fixed_time

It prints the table of section 10 and writes ``docs/figures/fixed_time.png``: the last entry
into the 1 m band and into each controller's ``converge_tol`` band against the initial distance
(log axes) for each controller, with the Remark-6 bound of the printed gains and the plant's
physical lower bound.
"""

from __future__ import annotations

import itertools
import json
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from auv_ftc_ros.apps.analysis.figures import CONTROLLER_COLORS
from auv_ftc_ros.apps.campaign.runner import read_rows
from auv_ftc_ros.apps.campaign.spec import CampaignSpec
from auv_ftc_ros.builders.scenario import build_plant, build_trajectory
from auv_ftc_ros.core.metrics import SETTLE_BAND_M

FIGURE = Path(__file__).parent / "figures" / "fixed_time.png"
BINS = (1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0)


def remark6_bound(
    k11: float,
    k12: float,
    k21: float,
    k22: float,
    gamma: float,
    sigma1: float,
    h: float,
    xi1: float,
    phi: float,
    theta1: float,
    aleph: float,
) -> float:
    """``T <= 2/(A aleph) + 1/(B aleph)`` (Remark 6 with the errata's Lemma 1), with ``A`` of
    (55) and ``B`` at most its first two terms (the others depend on a Young constant ``v``
    and are positive only for small ``v``; a smaller ``B`` only lengthens the bound).
    """
    a = min(
        math.sqrt(2) * k11,
        math.sqrt(2) * k21,
        math.sqrt(gamma * sigma1),
        math.sqrt(h * xi1),
        math.sqrt(phi * theta1),
    )
    b = min(4 * k12 - 1, 4 * k22 - 2)
    return 2 / (a * aleph) + 1 / (b * aleph)


def physical_lower_bound(
    distance: Sequence[float],
    u_top: float,
    tau_s: float,
    ref_speed: float,
    ref_reach: float,
    band: float,
) -> np.ndarray:
    """The earliest time the scored point can be within ``band`` of the reference, from rest
    ``distance`` away: it closes at most at its own speed, ``u_top (1 - exp(-t/tau))`` (full
    thrust against the linear surge damping), plus the reference's (which moves at most
    ``ref_speed`` and never farther than ``ref_reach`` from its start).
    """
    t = np.linspace(0.0, 2000.0, 200001)
    covered = u_top * (t - tau_s * (1.0 - np.exp(-t / tau_s))) + np.minimum(
        ref_speed * t, ref_reach
    )
    return np.interp(np.maximum(np.asarray(distance) - band, 0.0), covered, t)


def load_campaigns(out: Path) -> dict[str, tuple[list[dict[str, Any]], float]]:
    """Each controller's rows and its convergence tolerance (``summary.json``), by label."""
    dirs = {"practical": out} | {d.name: d for d in sorted((out / "compare").glob("*"))}
    return {
        label: (read_rows(d), json.loads((d / "summary.json").read_text())["converge_tol_m"])
        for label, d in dirs.items()
    }


def quantiles(values: Sequence[float]) -> str:
    """``median / p95`` of finite values, or a dash."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if not len(v):
        return "-"
    return f"{np.percentile(v, 50):.1f} / {np.percentile(v, 95):.1f}"


def main(out: Path) -> None:
    """Print the table and write the figure."""
    spec = CampaignSpec.load(out / "spec.yaml")
    scn = spec.base_scenario()
    p = build_plant(scn.params("plant")).params
    traj = build_trajectory(scn.params("reference"))
    ctl = scn.params("controller")
    sat_u = float(scn.params("actuator_channel").get("saturation")[0])
    if sat_u <= 0.0:
        raise SystemExit(f"{spec.scenario}: no surge saturation, so no top speed to bound with")
    u_top = sat_u / p.d11
    ts = np.linspace(0.0, scn.duration, 4001)
    pos = np.array([traj.sample(float(t)).pos for t in ts])
    speed = float(np.max(np.hypot(*np.gradient(pos, ts, axis=0).T)))
    reach = float(np.max(np.hypot(*(pos - pos[0]).T)))
    bound = remark6_bound(
        min(ctl.get("k11")),
        min(ctl.get("k12")),
        min(ctl.get("k21")),
        min(ctl.get("k22")),
        ctl.get("gamma"),
        ctl.get("sigma1"),
        min(ctl.get("h")),
        ctl.get("xi1"),
        min(ctl.get("phi")),
        ctl.get("theta1"),
        ctl.get("aleph"),
    )
    runs = load_campaigns(out)
    print(
        f"plant: u_top = {sat_u:.0f} N / d11 {p.d11:.0f} = {u_top:.1f} m/s, "
        f"tau = m11/d11 = {p.m11 / p.d11:.2f} s; reference {speed:.2f} m/s, reach {reach:.0f} m; "
        f"Remark-6 bound (printed gains) {bound:.1f} s"
    )
    at = physical_lower_bound([500.0, 1000.0], u_top, p.m11 / p.d11, speed, reach, SETTLE_BAND_M)
    print(f"physical lower bound into 1 m: {at[0]:.1f} s from 500 m, {at[1]:.1f} s from 1000 m")
    header = " | ".join(f"{lo:g}-{hi:g} m" for lo, hi in itertools.pairwise(BINS))
    print(f"| controller, band | {header} |")
    print("|---|" + "---|" * (len(BINS) - 1))
    lower = physical_lower_bound(
        np.array(BINS[1:]), u_top, p.m11 / p.d11, speed, reach, SETTLE_BAND_M
    )
    print(
        "| physical lower bound at the bin's top, 1 m | "
        + " | ".join(f"{x:.1f}" for x in lower)
        + " |"
    )
    for label, (rows, tol) in runs.items():
        for key, band in (("settle_time_s", SETTLE_BAND_M), ("settle_tol_time_s", tol)):
            cells = []
            for lo, hi in itertools.pairwise(BINS):
                sel = [r for r in rows if lo <= r["start_offset.distance"] < hi]
                ok = [r for r in sel if r["converged"]]
                cells.append(f"{quantiles([r.get(key) for r in ok])} ({len(ok)}/{len(sel)})")
            print(f"| {label}, {band:g} m | " + " | ".join(cells) + " |")
    for label, (rows, _) in runs.items():
        far = [r for r in rows if r["start_offset.distance"] >= 100.0 and r["converged"]]
        d = np.array([r["start_offset.distance"] for r in far], dtype=float)
        st = np.array([r["settle_time_s"] for r in far], dtype=float)
        slope, icpt = np.polyfit(d, st, 1) if len(far) > 2 else (math.nan, math.nan)
        print(
            f"{label}: beyond 100 m the 1 m settle time is {icpt:.1f} s + d / {1 / slope:.2f} m/s "
            f"(least squares over {len(far)} runs)"
        )  # the closing speed the bounds allow
    figure(runs, bound, u_top, p.m11 / p.d11, speed, reach, scn.duration)


def figure(
    runs: Mapping[str, tuple[Sequence[Mapping[str, Any]], float]],
    bound: float,
    u_top: float,
    tau_s: float,
    speed: float,
    reach: float,
    horizon: float,
) -> None:
    """Two panels (the 1 m band; each controller's own tolerance band), one colour per
    controller, the bounds as lines.
    """
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), sharey=True)
    d_line = np.logspace(0, 3, 200)
    for ax, key in ((axes[0], "settle_time_s"), (axes[1], "settle_tol_time_s")):
        for label, (rows, tol) in runs.items():
            band = SETTLE_BAND_M if key == "settle_time_s" else tol
            color = CONTROLLER_COLORS.get("fxtnn" if label == "practical" else label, "k")
            d = np.array([r["start_offset.distance"] for r in rows], dtype=float)
            st = np.array([r.get(key) if r.get(key) is not None else math.nan for r in rows], float)
            ok = np.array([bool(r["converged"]) for r in rows]) & np.isfinite(st)
            ax.scatter(
                d[ok],
                st[ok],
                s=8,
                alpha=0.6,
                color=color,
                label=f"{label}, {band:g} m band ({ok.sum()}/{len(rows)})",
            )
            if (~ok).any():
                ax.scatter(d[~ok], np.full((~ok).sum(), horizon), marker="x", s=20, color=color)
        lower = physical_lower_bound(d_line, u_top, tau_s, speed, reach, SETTLE_BAND_M)
        ax.plot(
            d_line,
            lower,
            "k-",
            lw=1.2,
            label=f"physical lower bound, 1 m ({u_top:.1f} m/s top speed)",
        )
        ax.axhline(
            bound,
            color="k",
            ls="--",
            lw=1.0,
            label=f"Remark 6 bound {bound:.1f} s (unsaturated analysis)",
        )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("initial distance of the scored point from eta_d(0) (m)")
        ax.set_ylim(0.3, 1.3 * horizon)
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=7, loc="upper left")
    axes[0].set_title("last entry into the 1 m band")
    axes[1].set_title("last entry into each controller's convergence band")
    axes[0].set_ylabel("settle time (s); x: not converged, at the horizon")
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(FIGURE, dpi=110)
    plt.close(fig)
    print(f"wrote {FIGURE}")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "results/fixed_time"))
