"""The table of a battery's cells in docs/scorecard.md, from the battery file itself (the one
place its facts live); ``test/test_scorecard.py`` checks that the page holds it.

    .venv/bin/python docs/scorecard_cells.py [v1]
"""

from __future__ import annotations

import sys

from auv_ftc_ros.apps.campaign.spec import SPEC_FIELDS
from auv_ftc_ros.apps.scorecard.battery import STATS, Battery

LABELS = {s.key: s.label for s in STATS}


def cells_table(which: str = "v1") -> str:
    """One row per cell: name, what it tests, scenario, runs, duration, the convergence test,
    the envelope and what ``--quick`` changes.
    """
    battery = Battery.load(which)
    lines = [
        "| cell | condition | scenario | runs | s | converged = within | envelope | --quick |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in battery.cells:
        s = {k: f.default for k, f in SPEC_FIELDS.items()} | dict(c.spec)  # with the defaults
        bounds = ", ".join(f"{LABELS[b.stat]} {b.text}" for b in c.envelope)
        q = c.doc("fxtnn", "quick")  # what --quick runs (the law only names the runs)
        added = q.get("set", [])[len(c.spec.get("set", [])) :]
        runs = f"{q['runs']} run" + ("s" if q["runs"] != 1 else "")
        quick = f"{runs}, {q.get('duration', '')} s, over {q.get('converge_window')} s"
        quick += f", {' '.join(added)}" if added else ""
        window = c.spec.get("converge_window", "last 20 s")
        lines.append(
            f"| `{c.name}` | {c.why} | {s['scenario']} | {s['runs']} "
            f"| {c.spec.get('duration', '')} | {s['converge_tol']} m over {window} s "
            f"| {bounds} | {quick} |"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.stdout.write(cells_table(*sys.argv[1:]))
