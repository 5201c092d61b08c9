r"""The breaking-point table and figure of docs/link.md: converged fraction and RMS error against
link loss and delay, per controller.

Run from the repository root (about 3 min on 2 cores)::

    .venv/bin/auv-ftc campaign src/auv_ftc_ros/campaigns/link_grid.yaml --out results/link \
        --compare baseline,los_pid
    .venv/bin/python docs/link_table.py results/link

It prints, per controller, the converged runs (of the seeds per cell) and the median RMS error
(m, 20 s to the end) for every loss and delay, the delay margin (the largest delay at which
every seed converged, at each loss), and writes ``docs/figures/link_grid.png``.
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from auv_ftc_ros.apps.campaign.runner import read_rows

FIGURE = Path(__file__).parent / "figures" / "link_grid.png"
LOSS, DELAY = "actuator_channel.link.loss", "actuator_channel.link.delay"


def cells(rows: list[dict[str, Any]]) -> dict[tuple[float, float], list[dict[str, Any]]]:
    """The runs of each (loss, delay) cell."""
    out: dict[tuple[float, float], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        out[(r[LOSS], r[DELAY])].append(r)
    return out


def main(out: Path) -> None:
    """Print the tables and write the figure."""
    dirs = {"practical": out} | {d.name: d for d in sorted((out / "compare").glob("*"))}
    runs = {label: cells(read_rows(d)) for label, d in dirs.items()}
    losses = sorted({k[0] for c in runs.values() for k in c})
    delays = sorted({k[1] for c in runs.values() for k in c})
    conv = {lb: np.zeros((len(losses), len(delays))) for lb in runs}
    rms = {lb: np.full((len(losses), len(delays)), np.nan) for lb in runs}
    for label, by_cell in runs.items():
        print(f"\n{label}: converged / runs, median RMS (m)\n")
        print("| loss \\ delay | " + " | ".join(f"{1000 * d:g} ms" for d in delays) + " |")
        print("|---|" + "---|" * len(delays))
        for i, loss in enumerate(losses):
            row = []
            for j, delay in enumerate(delays):
                rs = by_cell[(loss, delay)]
                ok = sum(bool(r["converged"]) for r in rs)
                vals = [
                    r["rms_error_m"]
                    for r in rs
                    if r.get("rms_error_m") is not None and not r.get("diverged")
                ]
                med = float(np.median(vals)) if vals else np.nan
                conv[label][i, j] = ok / len(rs)
                rms[label][i, j] = med
                div = sum(bool(r.get("diverged")) for r in rs)
                row.append(f"{ok}/{len(rs)}, {med:.3g}" + (f" ({div} div.)" if div else ""))
            print(f"| {100 * loss:g} % | " + " | ".join(row) + " |")
        margins = []
        for i, loss in enumerate(losses):
            full = [d for j, d in enumerate(delays) if conv[label][i, : j + 1].min() == 1.0]
            margins.append(
                f"{100 * loss:g} %: {1000 * full[-1]:g} ms" if full else f"{100 * loss:g} %: none"
            )
        print(f"\ndelay margin (every seed converged up to): {'; '.join(margins)}")
    figure(conv, rms, losses, delays)


def figure(
    conv: dict[str, np.ndarray],
    rms: dict[str, np.ndarray],
    losses: list[float],
    delays: list[float],
) -> None:
    """Converged fraction and median RMS as heat maps, one column per controller."""
    labels = list(conv)
    fig, axes = plt.subplots(2, len(labels), figsize=(4.2 * len(labels), 7.0), squeeze=False)
    for j, label in enumerate(labels):
        for i, (data, title, cmap, norm) in enumerate(
            (
                (conv[label], "converged fraction", "RdYlGn", matplotlib.colors.Normalize(0, 1)),
                (
                    rms[label],
                    "median RMS error (m)",
                    "viridis_r",
                    matplotlib.colors.LogNorm(0.02, 5.0),
                ),
            )
        ):
            ax = axes[i, j]
            im = ax.imshow(data, origin="lower", cmap=cmap, norm=norm, aspect="auto")
            ax.set_xticks(range(len(delays)), [f"{1000 * d:g}" for d in delays])
            ax.set_yticks(range(len(losses)), [f"{100 * x:g}" for x in losses])
            ax.set_xlabel("delay (ms)")
            ax.set_ylabel("loss (%)")
            ax.set_title(f"{label}: {title}", fontsize=9)
            for (a, b), v in np.ndenumerate(data):
                text = f"{v:.0%}" if i == 0 else (f"{v:.2g}" if np.isfinite(v) else "-")
                ax.text(b, a, text, ha="center", va="center", fontsize=6)
            fig.colorbar(im, ax=ax, shrink=0.8)
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(FIGURE, dpi=110)
    plt.close(fig)
    print(f"\nwrote {FIGURE}")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "results/link"))
