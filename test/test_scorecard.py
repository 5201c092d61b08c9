"""``auv-ftc scorecard`` (docs/scorecard.md): the packaged battery v1 is valid for every built-in
law and covers every condition the issue lists; a battery of two short cells
(``scorecard_mini.yaml``) run for the example plug-in beside fxtnn, a plug-in that diverges on
one cell and one only the scalar engine runs: the three outputs, the marks and their reasons,
the same numbers on a second run, resume, and the page in a real browser (Debian's chromium,
headless, driven by Playwright).
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from auv_ftc_ros.apps.scorecard.battery import STAT_KEYS, Battery
from auv_ftc_ros.apps.scorecard.run import plan
from auv_msgs_py.params import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
MINI = Path(__file__).with_name("scorecard_mini.yaml")
LAWS = ["hand_pd", "fxtnn", "diverging_law", "branching_law"]
CHROMIUM = os.environ.get("AUV_FTC_CHROMIUM", "/usr/bin/chromium")


def cli(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "auv_ftc_ros.apps.cli", "scorecard", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def numbers(card: dict[str, Any]) -> dict[str, Any]:
    """The card without what may differ between two runs of one command: wall-clock facts,
    and the command (its --out).
    """
    return {k: v for k, v in card.items() if k not in ("run", "command")}


def load(out: Path) -> dict[str, Any]:
    card: dict[str, Any] = json.loads((out / "scorecard.json").read_text())
    return card


@pytest.fixture(scope="module")
def mini(plugin_env, tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess[str]]:
    out = tmp_path_factory.mktemp("scorecard") / "one"
    res = cli(
        plugin_env,
        "--controller",
        "hand_pd",
        "--compare",
        ",".join(LAWS[1:]),
        "--battery",
        str(MINI),
        "--out",
        str(out),
        "--workers",
        "2",
    )
    assert res.returncode == 0, res.stderr
    return out, res


def test_v1_covers_every_condition_and_builds_for_every_builtin_law(tmp_path):
    battery = Battery.load("v1")
    assert battery.name == "v1" and len(battery.sha256) == 64
    specs = {c.name: c.spec for c in battery.cells}
    sets = {name: " ".join(s.get("set", [])) for name, s in specs.items()}
    scenarios = {s["scenario"] for s in specs.values()}
    assert {"paper", "paper_saturated", "otter", "remus100", "paper_mismatch"} <= scenarios
    assert any("start_offset" in s.get("vary", {}) and s["runs"] >= 64 for s in specs.values())
    for kind in ("loe=0.5", "bias=100.0", "lock=true", "profile=intermittent", "profile=ramp"):
        assert any(kind in text and "fault.u.start" not in text for text in sets.values()), kind
    for link in ("link.loss=", "link.delay=", "link.jitter=", "link.burst.enabled=true"):
        assert any(link in text for text in sets.values()), link
    assert any("disturbance.type=current" in text for text in sets.values())
    assert any("plant.actuator.port.fault.mode=loe" in text for text in sets.values())
    assert any("plant.vehicle.scale.damping" in s.get("vary", {}) for s in specs.values())
    for preset in ("nav_grade", "low_cost"):
        assert any(f"navigation.preset={preset}" in text for text in sets.values()), preset
    for cell in battery.cells:
        assert any(b.stat == "converged_pct" for b in cell.envelope), cell.name
    laws = ("fxtnn", "baseline", "los_pid")
    for tier in ("full", "quick"):
        for job in plan(battery.cells, laws, tier, tmp_path, "auto"):
            assert job.result is None, (job.cell.name, job.law, job.result)  # none refused
            assert job.spec is not None and job.spec.chunk_size == job.spec.runs
            assert job.spec.runs <= 8 if tier == "quick" else job.spec.runs >= 1
            assert job.engine == ("scalar" if job.spec.runs < 16 else "batch")


def test_the_quick_tier_and_a_judged_law_s_set_change_only_what_they_say():
    cell = Battery.load(MINI).select(["near"])[0]
    full, quick = cell.doc("fxtnn", "full"), cell.doc("fxtnn", "quick", ["plant.dt=0.002"])
    assert full["runs"] == 16 and quick["runs"] == 2
    assert (full["duration"], quick["duration"]) == (6.0, 4.0)
    assert quick["converge_window"] == [2.0, 4.0]
    assert quick["set"] == [*full["set"], "plant.dt=0.002"]
    assert full["controller"] == quick["controller"] == "fxtnn"


@pytest.mark.parametrize(
    ("doc", "words"),
    [
        ({"battery": "x", "cells": [], "extra": 1}, "unknown key(s) ['extra']"),
        ({"cells": [{}]}, "'battery' names the version"),
        ({"battery": "x", "cells": "a"}, "'cells' is a list"),
        ({"battery": "x", "envelope": {"speed": {"max": 1}}, "cells": [{}]}, "unknown number"),
        ({"battery": "x", "envelope": {"rms_m_p50": {"below": 1}}, "cells": [{}]}, "min or max"),
        ({"battery": "x", "cells": [{"name": "A b", "why": "w", "spec": {}}]}, "lower case"),
        ({"battery": "x", "cells": [{"name": "a", "spec": {"seed": 1}}]}, "'why' says"),
        (
            {"battery": "x", "cells": [{"name": "a", "why": "w", "spec": {"controller": "f"}}]},
            "the scorecard sets the law",
        ),
        ({"battery": "x", "cells": [{"name": "a", "why": "w", "spec": {}}]}, "states its seed"),
        (
            {"battery": "x", "cells": [{"name": "a", "why": "w", "spec": {"seed": 1}}] * 2},
            "unique",
        ),
    ],
)
def test_a_bad_battery_is_refused_with_the_reason(doc, words):
    with pytest.raises(ScenarioError) as err:
        Battery.from_dict(doc, Path("bad.yaml"))
    assert words in str(err.value)


def test_the_outputs_mark_each_cell_with_its_verdict_or_its_reason(mini):
    out, res = mini
    card = load(out)
    assert card["controllers"] == LAWS and card["battery"]["name"] == "mini"
    assert [c["name"] for c in card["cells"]] == ["near", "far"]
    assert (out / "report.html").is_file() and (out / "scorecard.md").is_file()
    cells = {c["name"]: c for c in card["cells"]}
    for cell in cells.values():
        for law in LAWS:
            r = cell["results"][law]
            assert r["verdict"] in ("pass", "fail"), (cell["name"], law, r)
            assert set(r["stats"]) == set(STAT_KEYS)
            # the numbers are the cell's runs: its runs.csv says the same
            with (out / "cells" / cell["name"] / law / "runs.csv").open() as f:
                rows = list(csv.DictReader(f))
            assert len(rows) == r["runs"] == 16
            assert sum(row["converged"] == "true" for row in rows) == r["converged"]
            assert r["stats"]["converged_pct"] == pytest.approx(100 * r["converged"] / 16)
        assert cell["better"] and set(cell["better"]) <= set(LAWS)
    # the law that branches on a value: the scalar engine, and the cell says why
    for cell in cells.values():
        r = cell["results"]["branching_law"]
        assert r["engine"] == "scalar" and r["notes"][0].startswith("scalar engine: controller:")
        assert cell["results"]["hand_pd"]["engine"] == "batch"
    # the law that diverges far from the path: those runs and why, the other cell clean
    far, near = cells["far"]["results"]["diverging_law"], cells["near"]["results"]["diverging_law"]
    assert far["verdict"] == "fail" and far["diverged"] == 16
    assert far["stats"]["rms_m_p50"] == "inf" and far["stats"]["converged_pct"] == 0.0
    assert any(n.startswith("diverged in 16/16 runs (run 0 at ") for n in far["notes"]), far
    assert near["diverged"] == 0 and not any("diverged" in n for n in near["notes"])
    # the threshold beside its number
    near_pd = cells["near"]["results"]["hand_pd"]
    settle = next(c for c in near_pd["checks"] if c["stat"] == "settle_s_p95")
    assert settle["threshold"] == 5.0 and settle["pass"] == (settle["value"] <= 5.0)
    assert card["totals"]["diverging_law"]["fail"] >= 1
    md = (out / "scorecard.md").read_text()
    assert md.splitlines()[0] == "# auv-ftc scorecard mini: hand_pd"  # whole, full tier
    assert "| cell | hand_pd | fxtnn | diverging_law | branching_law |" in md
    assert md.count("\n| near |") == 1 and md.count("\n| far |") == 1
    assert "diverging_law: diverged in 16/16 runs" in md
    assert "scorecard mini hand_pd:" in res.stdout and "ETA" in res.stderr


def test_a_second_run_gives_the_same_numbers_and_resume_computes_only_what_is_missing(
    mini, plugin_env, tmp_path
):
    first = load(mini[0])
    args = ["--controller", "hand_pd", "--compare", ",".join(LAWS[1:]), "--battery", str(MINI)]
    two = tmp_path / "two"
    res = cli(plugin_env, *args, "--out", str(two))
    assert res.returncode == 0, res.stderr
    assert numbers(load(two)) == numbers(first)
    assert first["run"]["runs_computed"] == load(two)["run"]["runs_computed"] == 128
    # a lost cell: --resume computes it alone, and the card is the same
    (two / "cells" / "far" / "fxtnn" / "chunks" / "chunk_00000.json").unlink()
    res = cli(plugin_env, *args, "--out", str(two), "--resume")
    assert res.returncode == 0, res.stderr
    assert load(two)["run"]["runs_computed"] == 16
    assert numbers(load(two)) == numbers(first)
    res = cli(plugin_env, *args, "--out", str(two))
    assert res.returncode == 2 and "holds a scorecard already; --resume" in res.stderr
    res = cli(plugin_env, *args[:3], "fxtnn", *args[4:], "--out", str(two), "--resume")
    assert res.returncode == 2 and "holds a different scorecard" in res.stderr


def test_ctrl_c_keeps_the_finished_cells_and_resume_computes_the_rest(mini, plugin_env, tmp_path):
    # one worker: six cells in turn, so work is left when the first is written
    out = tmp_path / "c"
    args = ["--controller", "fxtnn", "--compare", "baseline,los_pid", "--battery", str(MINI)]
    cmd = [sys.executable, "-m", "auv_ftc_ros.apps.cli", "scorecard", *args, "--out", str(out)]
    proc = subprocess.Popen(
        [*cmd, "--workers", "1"], env=plugin_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    deadline = time.monotonic() + 120
    while not list(out.glob("cells/*/*/chunks/chunk_*.json")):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    kept = len(list(out.glob("cells/*/*/chunks/chunk_*.json")))
    assert proc.returncode == 130, err
    assert 1 <= kept < 6 and not (out / "scorecard.json").exists()
    res = cli(plugin_env, *args, "--out", str(out), "--resume")
    assert res.returncode == 0, res.stderr
    card = load(out)
    assert card["run"]["runs_computed"] == 16 * (6 - kept)  # each cell once
    # fxtnn's entries are the runs of the first card (the same cells, seeds and law)
    first = {c["name"]: c["results"]["fxtnn"] for c in load(mini[0])["cells"]}
    assert {c["name"]: c["results"]["fxtnn"] for c in card["cells"]} == first


def test_a_cell_a_law_cannot_run_is_marked_and_the_others_go_on(plugin_env, tmp_path):
    out = tmp_path / "batch"
    res = cli(
        plugin_env,
        "--controller",
        "hand_pd",
        "--compare",
        "branching_law,raising_law,fxtnn",
        "--battery",
        str(MINI),
        "--cells",
        "near",
        "--engine",
        "batch",
        "--set",
        "controller.hand_pd.kp=500.0",  # above its range: every run of the judged law refused
        "--out",
        str(out),
    )
    assert res.returncode == 0, res.stderr
    (cell,) = load(out)["cells"]
    pd, branching, fxtnn = (cell["results"][law] for law in ("hand_pd", "branching_law", "fxtnn"))
    assert pd["verdict"] == "not run" and pd["reason"].startswith("refused: ")
    assert "hand_pd.kp" in pd["reason"] and "500" in pd["reason"]
    assert branching["verdict"] == "not run"
    assert branching["reason"].startswith("the batch engine cannot run it: controller:")
    raising = cell["results"]["raising_law"]
    assert (
        raising["verdict"] == "not run"
        and "ZeroDivisionError: the law's own bug" in (raising["reason"])
    )
    assert fxtnn["verdict"] in ("pass", "fail") and fxtnn["runs"] == 16
    assert cell["better"] == []  # one law ran: nothing to compare
    md = (out / "scorecard.md").read_text()
    assert "not run" in md and "(partial card: 1 of the battery's 2 cells)" in md.splitlines()[0]
    res = cli(plugin_env, "--controller", "hand_pd", "--battery", str(MINI), "--cells", "nope")
    assert res.returncode == 2 and "--cells: ['nope'] not in battery mini" in res.stderr


def test_the_report_in_a_real_browser(mini):
    from playwright.sync_api import sync_playwright

    assert shutil.which(CHROMIUM), f"no browser at {CHROMIUM}: `make browser` installs chromium"

    out = mini[0]
    page_url = (out / "report.html").resolve().as_uri()
    problems: list[str] = []
    outside: list[str] = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=CHROMIUM,
            args=[
                "--no-sandbox",  # root in CI
                "--disable-gpu",
                "--disable-background-networking",  # no connection attempts of its own
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
            ],
        )
        try:
            page = browser.new_page()
            page.on(
                "console",
                lambda m: (
                    problems.append(f"{m.type}: {m.text}")
                    if m.type in ("error", "warning")
                    else None
                ),
            )
            page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
            page.on(
                "request",
                lambda r: (
                    outside.append(r.url)
                    if r.url != page_url and not r.url.startswith("data:")
                    else None
                ),
            )
            page.goto(page_url, wait_until="load")
            rows = page.locator("#scorecard > tbody > tr")
            assert rows.count() == 2
            heads = page.locator("#scorecard > thead > tr > th").all_inner_texts()
            assert heads == ["cell", "condition", *LAWS]
            for i in range(2):
                laws = rows.nth(i).locator(":scope > td[data-law]")
                assert [laws.nth(j).get_attribute("data-law") for j in range(4)] == LAWS
                assert rows.nth(i).locator(":scope > td.better").count() >= 1
            far = page.locator('#scorecard > tbody > tr[data-cell="far"]')
            assert (
                "diverged in 16/16 runs" in far.locator('td[data-law="diverging_law"]').inner_text()
            )
            images = page.evaluate(
                "Array.from(document.images).map(i => [i.complete, i.naturalWidth,"
                " i.naturalHeight])"
            )
            assert len(images) == 3  # the overview and the judged law's two worst cells
            assert all(done and w > 100 and h > 100 for done, w, h in images), images
            page.check("#only-failed")  # the page's one script: hides the cells hand_pd passed
            verdicts = [rows.nth(i).get_attribute("data-judged") for i in range(2)]
            shown = [rows.nth(i).is_visible() for i in range(2)]
            assert shown == [v != "pass" for v in verdicts]
        finally:
            browser.close()
    assert problems == [] and outside == [], (problems, outside)


def test_the_page_holds_the_battery_s_own_table():
    doc = (ROOT / "docs" / "scorecard.md").read_text()
    table = subprocess.run(
        [sys.executable, str(ROOT / "docs" / "scorecard_cells.py")],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    begin, end = "<!-- scorecard-cells:begin -->\n", "<!-- scorecard-cells:end -->"
    assert doc[doc.index(begin) + len(begin) : doc.index(end)] == table, (
        "docs/scorecard.md: regenerate the cells' table with docs/scorecard_cells.py"
    )
