"""Fig. 9: what a Foxglove 3D panel shows, drawn from a bag's scene topics alone (the
``visualization_msgs/MarkerArray`` of :mod:`auv_ftc_ros.builders.recording.scene`): the travelled
and the reference trails, and the hull (in its fault-state colour), heading and thrust arrows
(applied ``tau`` solid, commanded ``mu`` pale) at a few instants.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Polygon

from auv_ftc_ros.builders.recording.bag import BagContents

MARKERS = "visualization_msgs/msg/MarkerArray"
HULL, HEADING, REFERENCE, TAU_U, MU_U, TAU_R, MU_R = range(7)


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def write_scene_figure(
    contents: BagContents, topic: str, path: Path, instants: int = 6
) -> Path | None:
    """Draw the scene of ``topic`` (resolved markers topic) into ``path``; ``None`` when the
    bag has no scene.
    """
    from auv_ftc_ros.builders.recording.bag import jazzy_typestore
    from auv_ftc_ros.builders.recording.scene import TRAIL_SEGMENT_S

    raw = contents.messages(topic)
    if not raw:
        return None
    ts = jazzy_typestore()
    cache: dict[int, Any] = {}

    def frame(k: int) -> Any:
        if k not in cache:
            cache[k] = ts.deserialize_cdr(raw[k], MARKERS).markers
        return cache[k]

    n = len(raw)
    picks = _instants(n, instants)
    # a trail segment is complete in the last frame before the next begins: decode only those
    step = n
    if n > 1:
        t0, t1 = (frame(k)[HULL].header.stamp for k in (0, 1))
        dt = (t1.sec - t0.sec) + (t1.nanosec - t0.nanosec) * 1e-9
        step = max(1, round(TRAIL_SEGMENT_S / dt)) if dt > 0 else 1
    fig, ax = plt.subplots(figsize=(7.5, 7.5), layout="constrained")
    trails: dict[int, Any] = {}
    for k in sorted({*range(step - 1, n, step), n - 1}):
        trails.update({m.id: m for m in frame(k) if m.id >= 100})
    for mid, m in sorted(trails.items()):
        xs, ys = [p.x for p in m.points], [p.y for p in m.points]
        ref = mid % 2 == 1
        ax.plot(
            xs,
            ys,
            color="0.3" if ref else (m.color.r, m.color.g, m.color.b),
            lw=0.8 if ref else 1.1,
            ls="--" if ref else "-",
            label=None if mid > 101 else ("reference" if ref else "travelled"),
        )
    for i, k in enumerate(picks):
        by_id = {m.id: m for m in frame(k)}
        _hull(
            ax,
            by_id[HULL],
            label="hull (green healthy, orange fault, red fail-safe)" if i == 0 else None,
        )
        for mid, label in (
            (TAU_U, "tau (applied)"),
            (MU_U, "mu (commanded)"),
            (TAU_R, None),
            (MU_R, None),
        ):
            a = by_id[mid]
            (p, q) = a.points
            rgba = (a.color.r, a.color.g, a.color.b, a.color.a)
            ax.annotate(
                "",
                (q.x, q.y),
                (p.x, p.y),
                arrowprops={"arrowstyle": "->", "lw": 1.4, "color": rgba},
            )
            if i == 0 and label:
                ax.plot([], [], color=rgba, label=label)
        r = by_id[REFERENCE].pose.position
        ax.plot(r.x, r.y, "o", color="black", ms=3, label="reference point" if i == 0 else None)
        t = by_id[HULL].header.stamp
        ax.annotate(
            f"{t.sec + t.nanosec * 1e-9:.0f} s",
            (by_id[HULL].pose.position.x, by_id[HULL].pose.position.y),
            xytext=(8, 8),
            textcoords="offset points",
            fontsize=7,
        )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m, ENU east)")
    ax.set_ylabel("y (m, ENU north)")
    ax.grid(True, lw=0.3)
    fig.legend(loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("Fig. 9: the 3D scene of the bag (auv/scene/markers), as Foxglove shows it")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _instants(n: int, count: int) -> Sequence[int]:
    """``count`` frames spread over the run, the first and the last included."""
    if n <= count:
        return range(n)
    return sorted({round(i * (n - 1) / (count - 1)) for i in range(count)})


def _hull(ax: Any, m: Any, label: str | None) -> None:
    x, y, psi = m.pose.position.x, m.pose.position.y, _yaw(m.pose.orientation)
    # drawn 3x its size, or a 2 m hull vanishes on a 200 m circle
    half_l, half_w = 1.5 * m.scale.x, 1.5 * m.scale.y
    c, s = math.cos(psi), math.sin(psi)
    corners = [
        (half_l * 1.3, 0.0),
        (half_l, half_w),
        (-half_l, half_w),
        (-half_l, -half_w),
        (half_l, -half_w),
    ]
    pts = [(x + c * px - s * py, y + s * px + c * py) for px, py in corners]
    ax.add_patch(
        Polygon(
            pts,
            closed=True,
            facecolor=(m.color.r, m.color.g, m.color.b),
            edgecolor="black",
            lw=0.6,
            zorder=4,
            label=label,
        )
    )
