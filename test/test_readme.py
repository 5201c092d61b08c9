"""Every command of the README and of the guides it points to (:data:`PAGES`) that can run here
runs, so none of them can go stale.

The fenced ``bash`` blocks are parsed in order, page after page. A block preceded by
``<!-- readme-test: skip (REASON) -->`` is not run (a ROS install, a Docker engine, or ``make``
itself); a block preceded by ``<!-- readme-test: live graph -->`` runs against a lock-step graph
the test starts, with its ``ROS_DOMAIN_ID`` for the ``export`` line. Everything else runs as
written, with these changes only, so that the whole README takes a minute or two:

- ``.venv/bin/auv-ftc`` is this interpreter's ``auv-ftc``; ``results/...`` is under a
  temporary directory (the commands run from the repository root);
- ``sim``, ``sil`` and ``bench sim/sil`` get ``--duration`` of a few seconds, ``sim``, ``sil`` and
  ``analyze`` ``--no-figures`` (drawing them cost 5-15 s a command; ``test_cli`` and ``test_bag``
  check the figures of ``sim --compare`` and of a graph's bag), ``sil --foxglove`` a free port;
  campaigns ``--runs 1 --workers 1 --engine scalar --no-figures``; ``bench sim`` and
  ``bench campaign`` one repeat and a small batch.

A command whose comment says ``refused`` must fail with a reason and no traceback; every other
command must exit 0, and one with ``--out`` must have written its results there.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

from conftest import fresh_domain, long_sil_run

ROOT = Path(__file__).resolve().parents[1]
MARKER = re.compile(r"<!-- readme-test: (skip \((?P<why>[^)]+)\)|live graph) -->")
SHORT = {"sim": "3", "sil": "1", "bench sil": "1"}  # a graph run costs its bring-up, not its length
# the pages whose commands run, in this order (a later page may read what an earlier one wrote)
PAGES = ("README.md", "docs/running.md", "docs/live-view.md", "docs/docker.md")


@dataclass
class Block:
    line: int  # line of the opening fence on its page

    @property
    def where(self) -> str:
        """``PAGE line N``, for messages."""
        return f"{self.page} line {self.line}"

    commands: list[str]
    marker: str  # "", "skip" or "live graph"
    page: str = "README.md"


def readme_blocks() -> list[Block]:
    """Every ``bash`` block of :data:`PAGES`, in order."""
    blocks = []
    for page in PAGES:
        lines = (ROOT / page).read_text().splitlines()
        i = 0
        while i < len(lines):
            if lines[i].strip() == "```bash":
                m = MARKER.search(lines[i - 1]) if i else None
                marker = "" if m is None else ("skip" if m.group("why") else "live graph")
                start, body = i + 1, []
                i += 1
                while lines[i].strip() != "```":
                    body.append(lines[i])
                    i += 1
                text = "\n".join(body).replace("\\\n", " ")
                commands = [c for c in text.splitlines() if c.strip()]
                blocks.append(Block(start, commands, marker, page))
            i += 1
    return blocks


def _set(words: list[str], flag: str, value: str) -> list[str]:
    if flag in words:
        words[words.index(flag) + 1] = value
        return words
    return [*words, flag, value]


def adapt(words: list[str], tmp: Path) -> list[str]:
    """The command as this test runs it (see the module docstring)."""
    assert words[0] == ".venv/bin/auv-ftc", f"not an auv-ftc command: {words}"
    words = [str(tmp / w) if w.startswith("results/") else w for w in words[1:]]
    sub = words[0] if words[0] != "bench" else f"bench {words[1]}"
    if sub in ("sim", "sil", "bench sil"):
        words = _set(words, "--duration", SHORT.get(sub, "3"))
    if sub in ("sim", "sil", "analyze") and "--no-figures" not in words:
        words.append("--no-figures")
    if sub == "sil" and "--foxglove" in words:  # any free port: 8765 may be taken on this host
        i = words.index("--foxglove")
        if i + 1 == len(words) or words[i + 1].startswith("--"):
            words.insert(i + 1, "127.0.0.1:0")
    elif sub == "bench sim":
        words = _set(_set(words, "--duration", "3"), "--repeat", "1")
    elif sub == "campaign":
        # the batch engine pays off over many runs; for one run the scalar loop is 10x faster
        words = _set(_set(_set(words, "--runs", "1"), "--workers", "1"), "--engine", "scalar")
        words.append("--no-figures")
    elif sub == "bench campaign":
        for flag, value in (
            ("--runs", "4"),
            ("--repeat", "1"),
            ("--duration", "2"),  # its breakdown runs the chunk three times (24 s at 5 s)
            ("--workers", "1"),
        ):
            words = _set(words, flag, value)
    return [sys.executable, "-m", "auv_ftc_ros.apps.cli", *words]


def run_block(block: Block, tmp: Path, env: dict[str, str]) -> None:
    for text in block.commands:
        words = shlex.split(text, comments=True)
        comment = text.partition(" # ")[2] if " # " in text else ""
        if words[0] == "export":
            continue  # the environment is the test's (the live graph's domain id)
        cmd = adapt(words, tmp)
        t0 = time.monotonic()
        res = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
        print(f"{time.monotonic() - t0:6.1f} s  {text.strip()[:90]}")
        where = f"{block.where}: {text.strip()}\n{res.stdout}\n{res.stderr}"
        assert "Traceback" not in res.stderr, where
        if "refused" in comment:
            assert res.returncode != 0 and res.stderr.strip(), where
            continue
        assert res.returncode == 0, where
        if "--out" in cmd:
            out = Path(cmd[cmd.index("--out") + 1])
            assert (out / "metrics.json").is_file() or (out / "summary.json").is_file(), where


def test_the_readme_has_the_blocks_this_test_knows():
    blocks = readme_blocks()
    assert {b.page for b in blocks} == set(PAGES)
    for page in PAGES:  # every fence of every page parsed, none swallowed by another
        fences = (ROOT / page).read_text().count("\n```bash\n")
        assert len([b for b in blocks if b.page == page]) == fences, page
    assert len([b for b in blocks if b.page == "README.md" and b.marker != "skip"]) >= 6
    assert [b.marker for b in blocks].count("live graph") == 1
    assert all(b.commands for b in blocks)


def _outputs_and_inputs(block: Block) -> tuple[set[str], set[str]]:
    """The ``results/...`` paths the block writes (``--out``) and the ones it reads."""
    written, read = set(), set()
    for text in block.commands:
        words = shlex.split(text, comments=True)
        for i, w in enumerate(words):
            if w.startswith("results/"):
                top = "/".join(w.split("/")[:2])
                (written if i and words[i - 1] == "--out" else read).add(top)
    return written, read


def lanes(blocks: list[Block], n: int = 2) -> list[list[Block]]:
    """The blocks in ``n`` lanes that can run at the same time: a block that reads what an
    earlier block wrote runs after it in its lane; the others go to the lane with the least
    work so far (in seconds, roughly: a graph bring-up 10, another command 2.5).
    """
    out: list[list[Block]] = [[] for _ in range(n)]
    cost = [0.0] * n
    writer: dict[str, int] = {}
    for block in blocks:
        written, read = _outputs_and_inputs(block)
        deps = {writer[r] for r in read if r in writer}
        assert len(deps) <= 1, f"{block.where} reads results of two lanes"
        lane = deps.pop() if deps else cost.index(min(cost))
        out[lane].append(block)
        cost[lane] += sum(10.0 if " sil " in f" {c} " else 2.5 for c in block.commands)
        cost[lane] += 10.0 if block.marker == "live graph" else 0.0
        writer.update(dict.fromkeys(written, lane))
    return out


def run_lane(blocks: list[Block], tmp: Path, env: dict[str, str]) -> int:
    """Run the blocks of one lane in order; the number of commands run."""
    ran = 0
    for block in blocks:
        if block.marker == "live graph":
            live_env = dict(env, ROS_DOMAIN_ID=str(fresh_domain()))
            with long_sil_run(tmp / "live", env=live_env) as proc:
                run_block(block, tmp, live_env)
                assert proc.poll() is None, "the live graph ended during the README's commands"
        else:
            run_block(block, tmp, env)
        ran += len(block.commands)
    return ran


def test_lanes_keep_a_reader_after_its_writer():
    blocks = [b for b in readme_blocks() if b.marker != "skip"]
    split = lanes(blocks)
    assert sorted(b.where for lane in split for b in lane) == sorted(b.where for b in blocks)
    for lane in split:
        others = {p for o in split if o is not lane for b in o for p in _outputs_and_inputs(b)[0]}
        for b in lane:
            assert not (_outputs_and_inputs(b)[1] & others), b.where
    assert all(split), "a lane without work"


# every command of the pages: 70-120 s on a loaded machine (docs/running.md, "Time limits")
@pytest.mark.timeout(600)
def test_every_readme_command_runs(tmp_path):
    """Every command, in two lanes at once (each with its own ``ROS_DOMAIN_ID``): the commands
    wait mostly on process start-up and graph bring-up, so two lanes take about half the time.
    """
    split = lanes([b for b in readme_blocks() if b.marker != "skip"])
    with ThreadPoolExecutor(max_workers=len(split)) as pool:
        futures = [
            pool.submit(
                run_lane,
                lane,
                tmp_path,
                dict(
                    os.environ,
                    ROS_DOMAIN_ID=str(fresh_domain()),
                    ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                ),
            )
            for lane in split
        ]
        ran = sum(f.result() for f in futures)
    assert ran >= 20
