"""``auv-ftc campaign``: a spec's runs cut into chunks, computed by a local process pool or a Dask
cluster, each finished chunk written atomically, then ``runs.csv``, ``summary.json`` and the
figures.

Execution: chunk ``c`` holds runs ``c * chunk_size ...``; its rows depend only on the spec and the
run ids (``spec.py``), so results do not depend on the chunk size or on who computes a chunk.
Locally, a pool of ``--workers`` processes (no server); a worker that dies takes its chunk with
it and the chunk is submitted again to a fresh pool. With ``--scheduler tcp://HOST:PORT`` the
chunks go to an existing Dask cluster (``dask scheduler``, ``dask worker``), which reschedules the
tasks of a lost worker itself. Each finished chunk is written to ``DIR/chunks/`` (a temporary file
renamed into place) and logged in ``DIR/chunks/done.jsonl``; Ctrl-C stops the workers and keeps
what is finished, and ``--resume`` computes only the chunks that are missing.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Hashable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from auv_ftc_ros.apps.campaign.batch_engine import unsupported_spec
from auv_ftc_ros.apps.campaign.engine import ignore_sigint, run_chunk
from auv_ftc_ros.apps.campaign.rows import ERROR_SERIES, worst_indices
from auv_ftc_ros.apps.campaign.spec import CampaignSpec
from auv_ftc_ros.apps.progress import Progress
from auv_msgs_py.params import ScenarioError
from auv_msgs_py.yaml_io import dump_text, load_text

QUANTILE_KEYS = (
    "settle_time_s",
    "peak_yaw_rate_rad_s",
    "peak_surge_speed_m_s",
    "max_error_post_fault_m",
    # the chatter after the transient (core.metrics.MetricsAccumulator.chatter)
    "mu_total_variation_per_s.u",
    "mu_total_variation_per_s.r",
    "mu_reversal_share.u",
    "mu_reversal_share.r",
    "quantizer_switches_per_s.u",
    "quantizer_switches_per_s.r",
    # what the controller read against the truth (a run with a navigation error)
    "navigation_error_rms.x",
    "navigation_error_rms.psi",
)
POOL_RETRIES = 3  # fresh pools after a worker died, before the campaign gives up
POLL_S = 0.2  # how often the waits for chunks look for Ctrl-C (_interruptible)
DEAD_WORKER_S = 10.0  # a dead worker the pool has not noticed by then breaks it (_run_local)


@dataclass(frozen=True)
class ChunkTask:
    """One chunk to compute: its campaign's spec document (with ``chunk_size``), its index and
    run ids, and the engine (``auto``, ``batch``, ``scalar``).
    """

    doc: Mapping[str, Any]
    chunk: int
    runs: list[int]
    engine: str


K = TypeVar("K", bound=Hashable)  # a task's key: the chunk (a campaign), (job, chunk) (a scorecard)


@dataclass
class Execution:
    """How the chunks are computed."""

    workers: int = 2
    scheduler: str | None = None
    engine: str = "auto"

    @property
    def name(self) -> str:
        """``local`` or ``dask``, for the summary."""
        return "dask" if self.scheduler else "local"


def resolved_engine(spec: CampaignSpec, engine: str) -> tuple[str, str | None]:
    """The engine ``auto`` stands for with this spec (``batch`` where it covers the scenario),
    and why the batch engine does not, when ``auto`` picks ``scalar``.
    """
    if engine != "auto":
        return engine, None
    why = unsupported_spec(spec)
    return ("batch" if why is None else "scalar"), why


def chunks_of(spec: CampaignSpec) -> list[list[int]]:
    """Run ids per chunk, in order."""
    size = spec.chunk_size
    return [list(range(i, min(i + size, spec.runs))) for i in range(0, spec.runs, size)]


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _chunk_path(out: Path, chunk: int) -> Path:
    return out / "chunks" / f"chunk_{chunk:05d}.json"


def prepare_out(spec: CampaignSpec, out: Path, resume: bool) -> None:
    """Create ``out`` for ``spec``, or check that it holds the same campaign (``resume``).

    Raises:
        ScenarioError: ``out`` holds something else, or a campaign without ``--resume``.

    """
    text = dump_text(spec.document)
    claim_out(out, "spec.yaml", text, load_text, "campaign", resume)
    (out / "chunks").mkdir(exist_ok=True)


def claim_out(
    out: Path, name: str, text: str, parse: Callable[[str], Any], what: str, resume: bool
) -> None:
    """Make ``out`` the directory of one ``what`` (a campaign, a scorecard) described by the file
    ``name`` with ``text``: new or empty, it is created and the file written; holding the same
    description (as ``parse`` reads it), it is taken only with ``resume``.

    Raises:
        ScenarioError: ``out`` holds another description, one without ``resume``, or files
            that are not a ``what``'s.

    """
    stored = out / name
    if stored.exists():
        if not resume:
            raise ScenarioError(f"{out} holds a {what} already; --resume to continue it")
        if parse(stored.read_text()) != parse(text):
            raise ScenarioError(f"{out} holds a different {what} ({name} differs); new --out")
        return
    if out.exists() and any(out.iterdir()):
        raise ScenarioError(f"{out} exists and is not a {what} directory; choose a new --out")
    out.mkdir(parents=True, exist_ok=True)
    _write_atomic(stored, text)


def pending_tasks(
    spec: CampaignSpec, out: Path, engine: str
) -> tuple[set[int], dict[int, ChunkTask]]:
    """The chunks of the campaign in ``out`` already on disk, and a task for each of the others
    (on ``engine``), by chunk index.
    """
    chunks = chunks_of(spec)
    have = finished_chunks(out, len(chunks))
    doc = spec.document
    todo = {c: ChunkTask(doc, c, runs, engine) for c, runs in enumerate(chunks) if c not in have}
    return have, todo


def finished_chunks(out: Path, n: int) -> set[int]:
    """Chunks whose results are on disk."""
    return {c for c in range(n) if _chunk_path(out, c).is_file()}


class RunTally:
    """The runs done and converged, shown as ``campaign: 384/1000 runs (38 %), 812 runs/min,
    ETA 45 s, converged 380/384`` (:class:`auv_ftc_ros.apps.progress.Progress`: every 2 s off a
    terminal, and the last line always).
    """

    def __init__(self, total: int, done: int, converged: int) -> None:
        self.total, self.done, self.converged = total, done, converged
        self.start_done = done
        self.view = Progress("campaign", float(total), after_s=0.0, every_s=2.0)

    def add(self, rows: Sequence[Mapping[str, Any]]) -> None:
        """Count a finished chunk and show the line."""
        self.done += len(rows)
        self.converged += sum(bool(r.get("converged")) for r in rows)
        new, dt = self.done - self.start_done, time.monotonic() - self.view.t0
        rate = 60.0 * new / dt if dt > 0 else 0.0
        eta = (self.total - self.done) / (rate / 60.0) if rate > 0 else math.inf
        self.view.line(
            f"{self.done}/{self.total} runs ({100 * self.done / self.total:.0f} %), "
            f"{rate:.0f} runs/min, ETA {eta:.0f} s, converged {self.converged}/{self.done}",
            final=self.done >= self.total,
        )

    def close(self) -> None:
        """End the line."""
        self.view.done()


@contextlib.contextmanager
def _interruptible() -> Iterator[Callable[[], None]]:
    """SIGINT and SIGTERM stop the campaign as Ctrl-C does (finished chunks kept for
    ``--resume``), also when it was started where SIGINT is ignored: a shell without job control
    starts a background command (``auv-ftc campaign ... &`` in a script) with SIGINT ignored,
    and Python then installs no KeyboardInterrupt handler.

    Yields the check the wait loops call every :data:`POLL_S`: it raises ``KeyboardInterrupt``
    once a signal came. The handler itself only records the first signal: one that raises can
    land inside ``threading.Condition.wait`` between its lock's release and re-acquisition, and
    the campaign then ends in "RuntimeError: release unlocked lock" instead of stopping (seen
    under load). A second signal raises at once, for a loop that stopped looking.
    """
    received: list[str] = []

    def record(signum: int, frame: Any) -> None:
        name = signal.Signals(signum).name
        if received:
            raise KeyboardInterrupt(name)
        received.append(name)

    def check() -> None:
        if received:
            raise KeyboardInterrupt(received[0])

    if threading.current_thread() is not threading.main_thread():
        yield check  # signals reach the main thread only; its handlers stay as they are
        return
    previous = {s: signal.signal(s, record) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield check
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _errors_path(out: Path, chunk: int) -> Path:
    return out / "chunks" / f"chunk_{chunk:05d}.errors.npz"


def save_chunk(out: Path, chunk: int, rows: list[dict[str, Any]], engine: str) -> None:
    """Write a finished chunk (its worst runs' error series first), and log it."""
    kept = {r["run"]: r.pop(ERROR_SERIES) for r in rows if ERROR_SERIES in r}
    if kept:  # before the chunk's rows: a chunk on disk has its series
        arrays = {f"{q}_{run}": a for run, (t, e) in kept.items() for q, a in (("t", t), ("e", e))}
        tmp = _errors_path(out, chunk).with_suffix(".tmp.npz")
        np.savez(tmp, **arrays)
        os.replace(tmp, _errors_path(out, chunk))
    _write_atomic(_chunk_path(out, chunk), json.dumps(rows))
    with (out / "chunks" / "done.jsonl").open("a") as log:
        log.write(
            json.dumps(
                {
                    "chunk": chunk,
                    "runs": len(rows),
                    "engine": engine,
                    "pid": os.getpid(),
                    "time": time.time(),
                }
            )
            + "\n"
        )


def run_tasks(
    tasks: Mapping[K, ChunkTask],
    execution: Execution,
    on_done: Callable[[K, list[dict[str, Any]]], None],
    on_error: Callable[[K, BaseException], None] | None = None,
) -> None:
    """Compute ``tasks`` (any keys) on the local pool or the Dask cluster of ``execution``, in
    the order given, calling ``on_done(key, rows)`` as each finishes; SIGINT or SIGTERM stops
    them (``KeyboardInterrupt``, what finished is kept by ``on_done``). With ``on_error``, a
    chunk whose computation raised (a plug-in's exception) is reported to it and the others go
    on; without, the error ends the call.
    """
    if not tasks:
        return
    run = _run_dask if execution.scheduler else _run_local
    with _interruptible() as check_stop:
        run(dict(tasks), execution, on_done, on_error, check_stop)


def _result(key: Any, fut: Any, on_done: Callable[..., None], on_error: Any) -> None:
    try:
        rows = fut.result()
    except BrokenProcessPool:
        raise
    except Exception as exc:
        if on_error is None:
            raise
        on_error(key, exc)
        return
    on_done(key, rows)


def _run_local(
    todo: dict[Any, ChunkTask],
    execution: Execution,
    on_done: Callable[..., None],
    on_error: Any,
    check_stop: Callable[[], None],
) -> None:
    retries = 0
    while todo:
        pool = ProcessPoolExecutor(max_workers=execution.workers, initializer=ignore_sigint)
        futures: dict[Future[list[dict[str, Any]]], Any] = {
            pool.submit(run_chunk, t.doc, t.chunk, t.runs, t.engine): key for key, t in todo.items()
        }
        workers = _workers(pool)
        dead_since: float | None = None
        try:
            while futures:
                done, _ = wait(futures, timeout=POLL_S, return_when=FIRST_COMPLETED)
                check_stop()
                if not done and any(w.exitcode is not None for w in workers):
                    # the pool marks itself broken when a worker dies; should it not (its
                    # manager blocked), the campaign must not wait for it
                    dead_since = dead_since or time.monotonic()
                    if time.monotonic() - dead_since > DEAD_WORKER_S:
                        raise BrokenProcessPool("a worker died and the pool did not notice")
                for fut in done:
                    key = futures.pop(fut)
                    _result(key, fut, on_done, on_error)
                    del todo[key]
        except BrokenProcessPool:
            _abandon(pool)
            retries += 1
            if retries > POOL_RETRIES:
                raise RuntimeError(f"the worker pool broke {retries} times; giving up") from None
            print(
                f"campaign: a worker died; {len(todo)} chunks go to a fresh pool", file=sys.stderr
            )
            continue
        except BaseException:
            _abandon(pool)  # a chunk in progress is lost, and recomputed on --resume
            raise
        pool.shutdown(wait=True, cancel_futures=True)


def _workers(pool: ProcessPoolExecutor) -> list[Any]:
    """The pool's worker processes (all started with the pool: the fork start method)."""
    return list((getattr(pool, "_processes", None) or {}).values())


def _abandon(pool: ProcessPoolExecutor) -> None:
    """Stop a pool without waiting for it: kill its workers, then reap them.

    A broken pool is not joined (``shutdown(wait=True)``): its manager thread waits for every
    worker and for the feeder of its call queue, and a worker the break left alive, or a feeder
    blocked on a pipe nobody reads, kept it waiting for good (a campaign was seen stuck there
    after a worker was killed, with one orphaned worker left). Killed workers release both.
    """
    workers = _workers(pool)
    for w in workers:
        w.kill()
    pool.shutdown(wait=False, cancel_futures=True)
    for w in workers:
        w.join(timeout=5.0)


def _run_dask(
    todo: dict[Any, ChunkTask],
    execution: Execution,
    on_done: Callable[..., None],
    on_error: Any,
    check_stop: Callable[[], None],
) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ScenarioError(
            "--scheduler needs Dask: pip install 'dask[distributed]' (requirements.txt pins it)"
        ) from None
    client = Client(execution.scheduler, timeout="20s")
    try:
        futures = {
            client.submit(run_chunk, t.doc, t.chunk, t.runs, t.engine, pure=False, retries=2): key
            for key, t in todo.items()
        }
        finished = as_completed(list(futures))
        while not finished.is_empty():
            check_stop()
            if not finished.has_ready():
                time.sleep(POLL_S)
                continue
            for fut in finished.next_batch(block=False):
                _result(futures[fut], fut, on_done, on_error)
    except BaseException:
        client.cancel(list(futures) if "futures" in locals() else [])
        raise
    finally:
        client.close()


def run_campaign(
    spec: CampaignSpec, out: Path, execution: Execution, resume: bool = False
) -> dict[str, Any]:
    """Compute every missing chunk, then write ``runs.csv``, ``summary.json`` and figures.

    Raises:
        ScenarioError: a directory that does not fit (see :func:`prepare_out`).
        KeyboardInterrupt: Ctrl-C; finished chunks stay on disk for ``--resume``.

    """
    prepare_out(spec, out, resume)
    engine, why = resolved_engine(spec, execution.engine)
    if why is not None:
        label = spec.controller or "default"
        print(
            f"campaign {label}: scalar engine (the batch engine cannot run it: {why})",
            file=sys.stderr,
        )
    have, todo = pending_tasks(spec, out, execution.engine)
    done_rows = [r for c in sorted(have) for r in load_chunk(out, c)]
    computed = sum(len(t.runs) for t in todo.values())
    progress = RunTally(spec.runs, len(done_rows), sum(bool(r["converged"]) for r in done_rows))
    t0 = time.monotonic()

    def on_done(c: int, rows: list[dict[str, Any]]) -> None:
        save_chunk(out, c, rows, execution.engine)
        progress.add(rows)

    try:
        run_tasks(todo, execution, on_done)
    finally:
        progress.close()
    _, summary = write_results(spec, out, time.monotonic() - t0, execution, computed, engine)
    return summary


def write_results(
    spec: CampaignSpec, out: Path, wall: float, execution: Execution, computed: int, engine: str
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """``runs.csv`` and ``summary.json`` of a campaign whose chunks are all on disk (``wall``,
    ``computed`` and ``engine``: this invocation's); returns its rows, by run id, and summary.
    """
    rows = [r for c in range(len(chunks_of(spec))) for r in load_chunk(out, c)]
    rows.sort(key=lambda r: r["run"])
    write_runs_csv(out / "runs.csv", spec, rows)
    summary = summarize(spec, rows, wall, execution, computed, engine)
    _write_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return rows, summary


def load_chunk(out: Path, chunk: int) -> list[dict[str, Any]]:
    """A finished chunk's rows."""
    rows: list[dict[str, Any]] = json.loads(_chunk_path(out, chunk).read_text())
    return rows


def columns(spec: CampaignSpec, rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """``runs.csv``'s columns: run, chunk, the drawn values, set, converged, refused, then every
    metric (in the order the first complete row has them).
    """
    head = ["run", "chunk", *(e.column for e in spec.entries), "set", "converged", "refused"]
    rest: list[str] = []
    for r in rows:
        for k in r:
            if k not in head and k not in rest:
                rest.append(k)
    return head + rest


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list):
        return json.dumps(value)
    return str(value)


def write_runs_csv(path: Path, spec: CampaignSpec, rows: Sequence[Mapping[str, Any]]) -> None:
    """One line per run, ordered by run id (floats written exactly, ``repr``)."""
    cols = columns(spec, rows)
    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([_cell(r.get(c)) for c in cols])
    os.replace(tmp, path)


def wilson(k: int, n: int, z: float = 1.959964) -> list[float]:
    """Wilson score interval of a proportion ``k / n`` (95 % by default)."""
    if n == 0:
        return [0.0, 1.0]
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return [max(0.0, centre - half), min(1.0, centre + half)]


def summarize(
    spec: CampaignSpec,
    rows: Sequence[Mapping[str, Any]],
    wall: float,
    execution: Execution,
    computed: int,
    engine: str,
) -> dict[str, Any]:
    """``summary.json`` (see docs/campaigns.md); ``engine`` the one that ran."""
    ok = [r for r in rows if r.get("converged")]
    refused = [r for r in rows if r.get("refused")]
    diverged = [r for r in rows if r.get("diverged")]
    quantiles = {}
    for key in QUANTILE_KEYS:
        vals = np.array([r[key] for r in ok if r.get(key) is not None], dtype=float)
        quantiles[key] = (
            {
                "p50": float(np.percentile(vals, 50)),
                "p95": float(np.percentile(vals, 95)),
                "max": float(vals.max()),
            }
            if len(vals)
            else None
        )

    worst = [
        {
            "run": r["run"],
            "window_error_max_m": r.get("window_error_max_m"),
            "converged": bool(r.get("converged")),
            "diverged": bool(r.get("diverged")),
            "set": r["set"],
        }
        for r in (rows[i] for i in worst_indices(rows))
    ]
    n = len(rows)
    return {
        "spec": spec.document,
        "runs": n,
        "converged": len(ok),
        "converged_fraction": len(ok) / n if n else 0.0,
        "converged_ci95": wilson(len(ok), n),
        "refused": len(refused),
        "diverged": len(diverged),
        "converge_tol_m": spec.converge_tol,
        "converge_window_s": list(spec.window),
        "quantiles_converged": quantiles,
        "worst": worst,
        "wall_time_s": wall,
        "runs_computed": computed,
        "runs_per_minute": 60.0 * computed / wall if wall > 0 and computed else None,
        "engine": engine,
        "execution": execution.name,
        "workers": execution.workers if not execution.scheduler else execution.scheduler,
    }


def compare_spec(spec: CampaignSpec, controller: str) -> CampaignSpec:
    """The same campaign (the same draws, so the same physical starts) for ``controller``."""
    doc = spec.document | {"controller": controller}
    doc.pop("variant", None) if controller != "fxtnn" else None
    return CampaignSpec.from_dict(doc)


def write_outputs(
    spec: CampaignSpec, out: Path, summary: Mapping[str, Any], workers: int = 1
) -> None:
    """The figures of a finished campaign (the worst runs' error series as their chunks kept
    them; one a chunk did not keep, as one of an older version, is re-run, on up to ``workers``
    local processes).
    """
    from auv_ftc_ros.apps.campaign.figures import write_campaign_figures

    rows = read_rows(out)
    kept = kept_errors(out, [w["run"] for w in summary["worst"]])
    write_campaign_figures(spec, rows, summary, out / "figures", workers, kept)


def kept_errors(
    out: Path, runs: Iterable[int] | None = None
) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """The error series the chunks kept (their worst runs'), by run id: of ``runs`` only (each
    chunk keeps ten), or all.
    """
    wanted = None if runs is None else set(runs)
    kept = {}
    for path in sorted((out / "chunks").glob("chunk_*.errors.npz")):
        with np.load(path) as arrays:
            for key in arrays.files:
                if not key.startswith("t_"):
                    continue
                run = int(key[2:])
                if wanted is None or run in wanted:
                    kept[run] = (arrays[key], arrays[f"e_{run}"])
    return kept


def read_rows(out: Path) -> list[dict[str, Any]]:
    """Every finished chunk's rows, by run id."""
    files = sorted((out / "chunks").glob("chunk_*.json"))
    rows = [r for f in files for r in json.loads(f.read_text())]
    return sorted(rows, key=lambda r: r["run"])


def side_by_side(
    specs: Mapping[str, CampaignSpec], outs: Mapping[str, Path], out: Path
) -> dict[str, Any]:
    """``compare.json`` and the overlaid settle-time figure of a ``--compare`` campaign."""
    from auv_ftc_ros.apps.campaign.figures import settle_vs_distance

    rows = {label: read_rows(o) for label, o in outs.items()}
    table = {}
    for label, o in outs.items():
        s = json.loads((o / "summary.json").read_text())
        table[label] = {
            k: s[k]
            for k in (
                "runs",
                "converged",
                "converged_fraction",
                "converged_ci95",
                "refused",
                "diverged",
                "quantiles_converged",
            )
        }
    first = next(iter(specs.values()))
    if any("start_offset.distance" in r for rr in rows.values() for r in rr):
        (out / "figures").mkdir(parents=True, exist_ok=True)
        settle_vs_distance(
            rows, first.base_scenario().duration, out / "figures" / "compare_settle_vs_distance.png"
        )
    result = {"controllers": list(outs), "summary": table}
    _write_atomic(out / "compare.json", json.dumps(result, indent=2) + "\n")
    return result
