"""What a new user meets first: wrong inputs refused up front, and the parameter list.

Each refusal: exit 2, the reason naming the parameter, and no output directory; for ``sil`` the
graph must not start (no ``logs/``, no node process: the refusal comes before the domain id is
picked, so the command prints nothing about a graph).
"""

import subprocess
import sys
from pathlib import Path

import pytest

from auv_ftc_ros.apps.params_doc import LISTED, node_table, render
from auv_ftc_ros.builders.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]

REFUSALS = [
    (
        ["--set", "plant.dt=0.02"],
        "scenario.control_period = 0.01 s must be a whole multiple of plant.dt = 0.02 s",
    ),
    (["--duration", "0"], "scenario.duration must be > 0 s"),
    (["--duration", "-5"], "scenario.duration = -5.0 is outside"),
    (["--duration", "0.004"], "shorter than one control period"),
    (["--set", "scenario.control_period=0.0105"], "whole multiple of plant.dt"),
    (
        ["--set", "actuator_channel.dead_zone.b_left=[20.0,-5.0]"],
        "dead_zone.b_left = 20.0 must be <= dead_zone.b_right = 10.0",
    ),
    (["--set", "actuator_channel.fault.u.duty=0.0"], "actuator_channel.fault.u: duty must lie in"),
    (
        ["--compare", "baseline", "--set", "controller.baseline.k1=[0.0,1.0]"],
        "--compare baseline: controller: baseline k1 must be > 0",
    ),
]


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "auv_ftc_ros.apps.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize("command", ["sim", "sil"])
@pytest.mark.parametrize(("args", "reason"), REFUSALS)
def test_bad_configurations_are_refused_before_anything_runs(tmp_path, command, args, reason):
    out = tmp_path / "run"
    res = cli(command, "--out", str(out), *args)
    assert res.returncode == 2, res.stdout + res.stderr
    assert reason in res.stderr
    assert "Traceback" not in res.stderr
    assert res.stderr.count("auv-ftc: error:") == 1
    assert not out.exists()
    if command == "sil":
        assert "ROS_DOMAIN_ID" not in res.stderr  # the graph was never started


def test_no_message_repeats_its_prefix(tmp_path):
    res = cli("sim", "--out", str(tmp_path / "x"), "--set", "actuator_channel.fault.r.loe=0.0")
    assert res.returncode == 2
    reason = res.stderr.removeprefix("auv-ftc: error: ")
    first = reason.split(":")[0]
    assert reason.count(first) == 1, reason


def test_short_runs_say_why_a_metric_is_missing(tmp_path):
    res = cli("sim", "--duration", "5", "--out", str(tmp_path / "x"), "--no-figures")
    assert res.returncode == 0, res.stderr
    assert "rms n/a (the run ends before 20 s" in res.stdout
    assert "max post-fault n/a (the run ends before the fault at 40 s)" in res.stdout


def test_docs_parameters_md_is_current():
    text = (ROOT / "docs" / "parameters.md").read_text()
    assert text == render(list(LISTED), None, markdown=True), (
        "docs/parameters.md is stale: `.venv/bin/auv-ftc params --format md > docs/parameters.md`"
    )


def test_params_lists_every_declared_parameter_with_the_scenario_values():
    res = cli("params", "--scenario", "line", "reference")
    assert res.returncode == 0, res.stderr
    for spec in node_table("reference"):
        assert spec.name in res.stdout
    line = next(ln for ln in res.stdout.splitlines() if ln.split()[:1] == ["trajectory.type"])
    assert "circle" in line and "line" in line.split()[2:]  # the default and the scenario's value
    assert Scenario.load("line").params("reference").get("trajectory.type") == "line"
    bad = cli("params", "no_such_node")
    assert bad.returncode == 2 and "unknown node 'no_such_node'" in bad.stderr


def test_each_controller_has_one_colour_and_a_diverged_run_says_why():
    from auv_ftc_ros.apps.analysis.figures import CONTROLLER_COLORS, color_for, divergence_note

    for name, colour in CONTROLLER_COLORS.items():
        for label in (name, f"{name}/practical (SIL)", f"{name} (offline)", f"{name} (bag)"):
            assert color_for(label) == colour
    note = divergence_note(
        "fxtnn/paper",
        {"diverged": True, "diverged_at_s": 0.01, "divergence_reason": "RK4 overflowed"},
    )
    assert note == "fxtnn/paper diverged at t = 0.010 s: RK4 overflowed"
    assert divergence_note("fxtnn/practical", {"diverged": False}) is None
