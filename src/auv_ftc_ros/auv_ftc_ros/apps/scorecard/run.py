"""``auv-ftc scorecard``: every cell of a battery run as a campaign for every law, on one pool of
workers (or a Dask cluster), then judged and written as ``scorecard.json``, ``scorecard.md`` and
``report.html`` (``docs/scorecard.md``).

Layout of ``OUT``: ``request.json`` (what was asked: battery, its hash, tier, laws, cells, set),
``cells/CELL/LAW/`` (a campaign directory each: ``spec.yaml``, ``chunks/``, ``runs.csv``,
``summary.json``), then the three outputs. Each cell is one chunk, and a chunk is written when it
is finished, so Ctrl-C keeps what is done and ``--resume`` computes only what is missing.
"""

from __future__ import annotations

import json
import math
import platform
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auv_ftc_ros.apps.campaign.batch_engine import unsupported_spec
from auv_ftc_ros.apps.campaign.runner import (
    ChunkTask,
    Execution,
    chunks_of,
    claim_out,
    pending_tasks,
    prepare_out,
    run_tasks,
    save_chunk,
    write_results,
)
from auv_ftc_ros.apps.campaign.spec import SPEC_FIELDS, CampaignSpec
from auv_ftc_ros.apps.progress import Progress
from auv_ftc_ros.apps.scorecard.battery import Battery, Cell
from auv_ftc_ros.apps.scorecard.judge import NOT_RUN, better, judge, not_run
from auv_msgs_py.params import ScenarioError

FORMAT = 1  # of scorecard.json
# What a job costs, for the engine "auto" picks, the order of the pool and the ETA: a batch
# chunk costs about the same per sample whatever its size (numpy's cost per call), a run through
# sim's loop about a sixteenth of that. One run of the paper scenario (200 s) took 6.8 s through
# sim's loop and 100 s as a batch of one; a quick cell of 8 runs, 54-61 s against 109-114 s
# (docs/scorecard.md, "Speed"). So a cell of fewer than 16 runs goes to the scalar engine.
SCALAR_RUN_SHARE = 1.0 / 16.0


@dataclass
class Job:
    """One cell for one law: its campaign (``None`` if refused), where it goes, its engine."""

    cell: Cell
    law: str
    out: Path
    spec: CampaignSpec | None = None
    engine: str = "auto"
    engine_note: str | None = None
    result: dict[str, Any] | None = None  # set early when the law cannot run the cell
    computed: int = 0  # runs this invocation computed (not the ones resumed from disk)

    @property
    def runs(self) -> int:
        """How many runs the job has (none when refused)."""
        return 0 if self.spec is None else self.spec.runs

    @property
    def cost(self) -> float:
        """Its estimated cost (:data:`SCALAR_RUN_SHARE`), in seconds of a batch chunk."""
        if self.spec is None:
            return 0.0
        duration = self.spec.base_scenario().duration
        if self.engine == "scalar":
            return self.spec.runs * duration * SCALAR_RUN_SHARE
        return duration * len(chunks_of(self.spec))


def plan(
    cells: Sequence[Cell],
    laws: Sequence[str],
    tier: str,
    out: Path,
    engine: str,
    extra_set: Sequence[str] = (),
) -> list[Job]:
    """Every (cell, law) job; a law's refusal of a cell is its result (not an error).

    ``extra_set`` goes to the judged law's runs only (the first of ``laws``).
    """
    jobs = []
    for cell in cells:
        for i, law in enumerate(laws):
            job = Job(cell, law, out / "cells" / cell.name / law)
            doc = cell.doc(law, tier, extra_set if i == 0 else ())
            jobs.append(job)
            try:
                job.spec = CampaignSpec.from_dict(doc)
                job.spec.chunk_size = job.spec.runs  # one chunk: a batch costs per sample
                why = unsupported_spec(job.spec)
            except ScenarioError as exc:
                job.result = not_run(f"refused: {exc}")
                continue
            except Exception as exc:  # a plug-in's own error while it is built: its cells only
                job.result = not_run(f"the law raised {type(exc).__name__}: {exc}")
                continue
            if engine == "batch" and why is not None:
                job.result = not_run(f"the batch engine cannot run it: {why}")
            elif engine == "auto" and why is not None:
                job.engine, job.engine_note = "scalar", f"scalar engine: {why}"
            elif engine == "auto" and job.spec.runs * SCALAR_RUN_SHARE < 1.0:
                job.engine = "scalar"  # faster for a few runs (SCALAR_RUN_SHARE)
            else:
                job.engine = "batch" if engine == "auto" else engine
    return jobs


class Tally:
    """``scorecard: 12/76 cells, 1034/2400 runs (43 %), ETA 3 min`` on stderr; the share and the
    ETA in the jobs' estimated cost (:attr:`Job.cost`).
    """

    def __init__(self, jobs: Sequence[Job], done: set[int]) -> None:
        to_run = [j for j in jobs if j.result is None]
        self.total_cells = len(to_run)
        self.total_runs = sum(j.runs for j in to_run)
        self.total_s = sum(j.cost for j in to_run)
        self.done_s = sum(jobs[i].cost for i in done)
        self.start_s = self.done_s
        self.cells = len(done)
        self.runs = sum(jobs[i].runs for i in done)
        self.view = Progress("scorecard", self.total_s, after_s=0.0, every_s=5.0)
        self.t0 = time.monotonic()

    def add(self, job: Job) -> None:
        """Count a finished job and show the line."""
        self.cells += 1
        self.runs += job.runs
        self.done_s += job.cost
        rate = (self.done_s - self.start_s) / max(time.monotonic() - self.t0, 1e-9)
        eta = (self.total_s - self.done_s) / rate if rate > 0 else math.inf
        pct = 100 * self.done_s / self.total_s if self.total_s else 100.0
        self.view.line(
            f"{self.cells}/{self.total_cells} cells, {self.runs}/{self.total_runs} runs "
            f"({pct:.0f} %), ETA {_duration(eta)} ({job.cell.name} {job.law} done)",
            final=self.cells >= self.total_cells,
        )


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    return f"{s:.0f} s" if s < 120 else f"{s / 60:.1f} min"


def run_scorecard(
    battery: Battery,
    laws: Sequence[str],
    out: Path,
    execution: Execution,
    tier: str = "full",
    cells: Sequence[str] | None = None,
    extra_set: Sequence[str] = (),
    resume: bool = False,
    command: str = "",
) -> dict[str, Any]:
    """Run (or resume) a scorecard and write ``scorecard.json``; returns its content.

    Raises:
        ScenarioError: a bad request or an ``out`` that does not fit.
        KeyboardInterrupt: Ctrl-C; finished cells stay on disk for ``--resume``.

    """
    chosen = battery.select(cells)
    request = {
        "battery": battery.name,
        "sha256": battery.sha256,
        "tier": tier,
        "controllers": list(laws),
        "cells": [c.name for c in chosen],
        "set": list(extra_set),
        "engine": execution.engine,
    }
    claim_out(
        out, "request.json", json.dumps(request, indent=2) + "\n", json.loads, "scorecard", resume
    )
    jobs = plan(chosen, laws, tier, out, execution.engine, extra_set)
    tasks: dict[tuple[int, int], ChunkTask] = {}  # (job, chunk)
    done: set[int] = set()
    for i, job in enumerate(jobs):
        if job.result is not None or job.spec is None:
            continue
        prepare_out(job.spec, job.out, resume)
        _, missing = pending_tasks(job.spec, job.out, job.engine)
        if not missing:
            done.add(i)
        tasks.update(((i, c), task) for c, task in missing.items())
    # the longest first, so the pool's last minutes are not one long cell alone
    order = sorted(tasks, key=lambda k: -jobs[k[0]].cost)
    remaining = Counter(i for i, _ in tasks)  # chunks left per job
    tally = Tally(jobs, done)
    t0 = time.monotonic()

    def on_done(key: tuple[int, int], rows: list[dict[str, Any]]) -> None:
        i, c = key
        job = jobs[i]
        if job.result is not None:  # another chunk of it raised: the job is marked already
            return
        save_chunk(job.out, c, rows, job.engine)
        job.computed += len(rows)
        remaining[i] -= 1
        if remaining[i] == 0:
            tally.add(job)

    def on_error(key: tuple[int, int], exc: BaseException) -> None:
        i, _ = key
        job = jobs[i]
        if job.result is not None:
            return
        job.result = not_run(f"the law raised {type(exc).__name__}: {exc}")
        print(f"scorecard: {job.cell.name} {job.law}: {job.result['reason']}", file=sys.stderr)
        remaining[i] = -1
        tally.add(job)

    try:
        run_tasks({k: tasks[k] for k in order}, execution, on_done, on_error)
    finally:
        tally.view.done()
    wall = time.monotonic() - t0
    return assemble(battery, chosen, jobs, laws, tier, extra_set, command, execution, wall, out)


def _finish(job: Job, execution: Execution) -> dict[str, Any]:
    """The job's result: judged from its rows (``runs.csv`` and ``summary.json`` written as a
    campaign's), or the reason it did not run.
    """
    if job.result is not None:
        return job.result
    assert job.spec is not None
    rows, summary = write_results(job.spec, job.out, 0.0, execution, job.computed, job.engine)
    result = judge(job.cell, rows)
    result["engine"] = job.engine
    if job.engine_note:
        result["notes"] = [job.engine_note, *result["notes"]]
    worst = summary["worst"]
    result["worst_run"] = worst[0]["run"] if worst else None
    return result


def assemble(
    battery: Battery,
    cells: Sequence[Cell],
    jobs: Sequence[Job],
    laws: Sequence[str],
    tier: str,
    extra_set: Sequence[str],
    command: str,
    execution: Execution,
    wall: float,
    out: Path,
) -> dict[str, Any]:
    """``scorecard.json``: every number, each cell's definition and envelope, the provenance;
    wall-clock facts only under ``run`` (a second run gives the same file but for them).
    """
    by_cell: dict[str, dict[str, dict[str, Any]]] = {c.name: {} for c in cells}
    specs: dict[str, CampaignSpec] = {}
    for job in jobs:
        by_cell[job.cell.name][job.law] = _finish(job, execution)
        if job.spec is not None:
            specs.setdefault(job.cell.name, job.spec)
    rows = []
    for cell in cells:
        results = by_cell[cell.name]
        spec = specs.get(cell.name)
        rows.append(
            {
                "name": cell.name,
                "why": cell.why,
                "scenario": cell.spec.get("scenario", SPEC_FIELDS["scenario"].default),
                "runs": spec.runs if spec else None,
                "seed": cell.spec.get("seed"),
                "duration_s": spec.base_scenario().duration if spec else None,
                "converge_tol_m": spec.converge_tol if spec else None,
                "converge_window_s": list(spec.window) if spec else None,
                "set": list(spec.fixed) if spec else list(cell.spec.get("set", [])),
                "vary": [e.column for e in spec.entries] if spec else [],
                "envelope": [
                    {"stat": b.stat, "bound": b.op, "threshold": b.value} for b in cell.envelope
                ],
                "results": results,
                "better": better(results),
            }
        )
    totals = {
        law: {
            v: sum(by_cell[c.name][law]["verdict"] == v for c in cells)
            for v in ("pass", "fail", NOT_RUN)
        }
        for law in laws
    }
    card = {
        "format": FORMAT,
        "battery": {
            "name": battery.name,
            "sha256": battery.sha256,
            "file": battery.path.name,
            "description": battery.description,
        },
        "tier": tier,
        "battery_cells": len(battery.cells),  # more than the card's: a partial card (--cells)
        "controller": laws[0],
        "controllers": list(laws),
        "set": list(extra_set),
        "command": command,
        "provenance": provenance(laws),
        "cells": rows,
        "totals": totals,
        "run": {
            "wall_time_s": wall,
            "runs_computed": sum(j.computed for j in jobs),
            "execution": execution.name,
            "workers": execution.workers if not execution.scheduler else execution.scheduler,
            "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        },
    }
    (out / "scorecard.json").write_text(
        json.dumps(jsonable(card), indent=2, allow_nan=False) + "\n"
    )
    return card


def jsonable(value: Any) -> Any:
    """``value`` with every infinite float as the string ``"inf"`` (JSON has no infinity)."""
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, Mapping):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    return value


def provenance(laws: Sequence[str]) -> dict[str, Any]:
    """The versions a reader needs to reproduce the numbers: the packages, the checkout's commit
    (when run from one), Python and numpy, and each law's distribution.
    """
    from importlib.metadata import PackageNotFoundError, entry_points, version

    import numpy as np

    from auv_ftc_ros.builders.plugins import ENTRY_POINT_GROUP

    packages: dict[str, str | None] = {}
    for name in ("auv_ftc_ros", "auv_plant_sim", "auv_msgs_py"):
        try:
            packages[name] = version(name)
        except PackageNotFoundError:
            packages[name] = None
    controllers: dict[str, str] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in laws:
            dist = ep.dist
            controllers[ep.name] = f"{dist.name} {dist.version}" if dist is not None else ep.value
    return {
        "packages": packages,
        "git": _git_commit(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "controllers": controllers,
    }


def _git_commit() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("-dirty" if dirty else "")
