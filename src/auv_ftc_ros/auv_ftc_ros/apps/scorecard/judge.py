"""A cell's numbers for one law from its campaign rows, the envelope checks, the verdict, and the
better law of a row (``docs/scorecard.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_ftc_ros.apps.scorecard.battery import STATS, Bound, Cell

# the outcome of one (cell, law): ran (judged: pass or fail), or not (with the reason)
PASS, FAIL, NOT_RUN = "pass", "fail", "not run"


def quantile(values: Sequence[float], q: float) -> float | None:
    """The empirical ``q`` quantile (no interpolation, so a share of ``inf`` stays ``inf``)."""
    if not values:
        return None
    return float(np.quantile(np.asarray(values, dtype=float), q, method="inverted_cdf"))


def _value(row: Mapping[str, Any], column: str) -> float | None:
    if row.get("diverged"):
        return math.inf
    v = row.get(column)
    if v is None:
        # never settled into the band: an unbounded settle time; otherwise not measured
        return math.inf if column == "settle_tol_time_s" else None
    return float(v)


def cell_stats(rows: Sequence[Mapping[str, Any]]) -> dict[str, float | None]:
    """Every :data:`~auv_ftc_ros.apps.scorecard.battery.STATS` number over the runs not
    refused (``converged_pct`` over all runs: a refused run did not converge).
    """
    ran = [r for r in rows if not r.get("refused")]
    out: dict[str, float | None] = {}
    for stat in STATS:
        if stat.column is None:
            out[stat.key] = 100.0 * sum(bool(r.get("converged")) for r in rows) / len(rows)
            continue
        assert stat.quantile is not None
        values = [v for r in ran if (v := _value(r, stat.column)) is not None]
        out[stat.key] = quantile(values, stat.quantile)
    return out


def checks(envelope: Sequence[Bound], stats: Mapping[str, float | None]) -> list[dict[str, Any]]:
    """Each bound of the envelope with the number it judges and whether it holds."""
    return [
        {
            "stat": b.stat,
            "bound": b.op,
            "threshold": b.value,
            "value": stats.get(b.stat),
            "pass": b.holds(stats.get(b.stat)),
        }
        for b in envelope
    ]


def notes(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """What a reader must know of the runs beyond the numbers: divergences and refusals, each
    with the first run's time and reason.
    """
    out = []
    n = len(rows)
    diverged = [r for r in rows if r.get("diverged")]
    if diverged:
        first = min(diverged, key=lambda r: r["run"])
        at = first.get("diverged_at_s")
        when = f" at {float(at):.2f} s" if at is not None else ""
        out.append(
            f"diverged in {len(diverged)}/{n} runs (run {first['run']}{when}: "
            f"{first.get('divergence_reason') or 'no reason given'})"
        )
    refused = [r for r in rows if r.get("refused")]
    if refused:
        first = min(refused, key=lambda r: r["run"])
        out.append(f"refused {len(refused)}/{n} runs (run {first['run']}: {first['refused']})")
    return out


def judge(cell: Cell, rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The result of one law in one cell from the cell's rows: numbers, checks, verdict, notes.
    A cell whose every run was refused is not run (the first refusal is the reason).
    """
    if all(r.get("refused") for r in rows):
        return not_run(f"every run refused: {rows[0]['refused']}")
    stats = cell_stats(rows)
    result = checks(cell.envelope, stats)
    return {
        "verdict": PASS if all(c["pass"] for c in result) else FAIL,
        "runs": len(rows),
        "converged": sum(bool(r.get("converged")) for r in rows),
        "diverged": sum(bool(r.get("diverged")) for r in rows),
        "refused": sum(bool(r.get("refused")) for r in rows),
        "stats": stats,
        "checks": result,
        "notes": notes(rows),
    }


def not_run(reason: str) -> dict[str, Any]:
    """The result of a cell a law could not run, with the reason."""
    return {"verdict": NOT_RUN, "reason": reason, "notes": [reason]}


def rank_key(result: Mapping[str, Any]) -> tuple[float, float, float]:
    """Larger is better: passed, then the share converged, then a smaller median RMS error."""
    stats = result["stats"]
    rms = stats.get("rms_m_p50")
    return (
        1.0 if result["verdict"] == PASS else 0.0,
        float(stats["converged_pct"]),
        -(math.inf if rms is None else float(rms)),
    )


def better(results: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The better law(s) of a row (ties all marked); none when fewer than two laws ran."""
    ran = {law: r for law, r in results.items() if r["verdict"] != NOT_RUN}
    if len(ran) < 2:
        return []
    keys = {law: rank_key(r) for law, r in ran.items()}
    best = max(keys.values())
    return [law for law, k in keys.items() if k == best]
