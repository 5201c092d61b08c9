"""``python docs/dump_series.py OUT [--compare OTHER]``: every packaged scenario's single-run time
series (and the comparison controllers on the paper scenario, LOS-PID on the line), one ``.npz``
per case in ``OUT``; with ``--compare OTHER`` (a directory another checkout wrote), whether
every signal is bit-identical. This is how "no result moves" is checked across a change: run it
in both checkouts (or with ``PYTHONPATH`` pointing at the other tree's three packages).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from auv_ftc_ros.offline import configure, run_offline
from auv_ftc_ros.scenario import Scenario, list_scenarios

CASES = [(n, None) for n in list_scenarios()] + [
    ("paper", "baseline"),
    ("paper", "los_pid"),
    ("paper", "open_loop"),
    ("line", "los_pid"),
]


def main() -> int:
    """Dump, and compare when asked; exit 1 when a series differs."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out", type=Path)
    ap.add_argument("--compare", type=Path)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    differ = 0
    for name, ctl in CASES:
        series = run_offline(configure(Scenario.load(name), ctl)).result.series
        path = args.out / f"{name}_{ctl or 'default'}.npz"
        np.savez(path, **series)
        verdict = ""
        if args.compare is not None:
            other = np.load(args.compare / path.name)
            same = sorted(other.files) == sorted(series) and all(
                np.array_equal(other[k], series[k], equal_nan=True) for k in series
            )
            differ += not same
            verdict = ": bit-identical" if same else ": DIFFERENT"
        print(f"{path.name} ({len(series['t'])} samples, {len(series)} signals){verdict}")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
