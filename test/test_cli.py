"""The ``auv-ftc`` command as a user runs it: a separate process, files on disk."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from auv_ftc_ros.bench.sim import breakdown
from conftest import run_scenario

REQUIRED_METRICS = {
    "scenario",
    "controller",
    "variant",
    "diverged",
    "diverged_at_s",
    "duration_s",
    "control_period_s",
    "rms_error_m",
    "settle_time_s",
    "max_error_post_fault_m",
    "quantizer_switches",
    "tau_u_range",
    "tau_r_range",
    "peak_surge_speed_m_s",
    "peak_yaw_rate_rad_s",
    "wall_time_s",
    "real_time_factor",
}
REQUIRED_SERIES = {
    "t",
    "x",
    "y",
    "psi",
    "u",
    "v",
    "r",
    "x_d",
    "y_d",
    "mu_u",
    "mu_r",
    "q_u",
    "q_r",
    "tau_u",
    "tau_r",
    "d_u",
    "d_v",
    "d_r",
}


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "auv_ftc_ros.apps.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_sim_writes_metrics_series_and_figures(tmp_path):
    out = tmp_path / "run"
    res = cli("sim", "--scenario", "paper", "--duration", "45", "--out", str(out), "--compare")
    assert res.returncode == 0, res.stderr
    lines = [ln for ln in res.stdout.splitlines() if ln.strip()]
    assert len(lines) == 2 and "fxtnn/practical" in lines[0] and "baseline" in lines[1]
    m = json.loads((out / "metrics.json").read_text())
    assert REQUIRED_METRICS <= m.keys()
    assert m["duration_s"] == 45.0 and m["diverged"] is False
    assert set(m["quantizer_switches"]) == {"u", "r"}
    series = np.load(out / "timeseries.npz")
    assert REQUIRED_SERIES <= set(series.files)
    assert len(series["t"]) == 4500 and series["t"][1] - series["t"][0] == pytest.approx(0.01)
    assert json.loads((out / "baseline" / "metrics.json").read_text())["controller"] == "baseline"
    figs = sorted((out / "figures").glob("fig*.png"))
    assert len(figs) == 7
    for f in figs:
        data = f.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_sim_compare_takes_a_list_and_refuses_unknown_names_up_front(tmp_path):
    out = tmp_path / "run"
    res = cli(
        "sim", "--duration", "3", "--out", str(out), "--no-figures", "--compare", "baseline,los_pid"
    )
    assert res.returncode == 0, res.stderr
    lines = [ln for ln in res.stdout.splitlines() if ln.strip()]
    assert len(lines) == 3 and "baseline" in lines[1] and "los_pid" in lines[2]
    for name in ("baseline", "los_pid"):
        m = json.loads((out / name / "metrics.json").read_text())
        assert m["controller"] == name and m["duration_s"] == 3.0
    bad = cli("sim", "--duration", "3", "--out", str(tmp_path / "bad"), "--compare", "baseline,pid")
    assert bad.returncode == 2 and "--compare" in bad.stderr and "'pid'" in bad.stderr
    assert not (tmp_path / "bad").exists()


def test_paper_variant_reports_divergence_and_exits_zero(tmp_path):
    res = cli(
        "sim", "--variant", "paper", "--duration", "5", "--out", str(tmp_path), "--no-figures"
    )
    assert res.returncode == 0, res.stderr
    assert "DIVERGED at t=" in res.stdout and len(res.stdout.strip().splitlines()) == 1
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["diverged"] is True and m["diverged_at_s"] is not None
    assert "NaN" not in (tmp_path / "metrics.json").read_text()


def test_bad_input_is_a_clear_error(tmp_path):
    res = cli("sim", "--set", "controller.k22=[0.4,0.4]", "--out", str(tmp_path))
    assert res.returncode == 2
    assert "condition (51)" in res.stderr and "Traceback" not in res.stderr
    res = cli("sim", "--scenario", "nope", "--out", str(tmp_path))
    assert res.returncode == 2 and "no scenario named 'nope'" in res.stderr
    assert not (tmp_path / "metrics.json").exists()


def test_bench_prints_numbers():
    res = cli("bench", "sim", "--duration", "2", "--repeat", "2", "--breakdown")
    assert res.returncode == 0, res.stderr
    assert "real-time factor median" in res.stdout and "control steps/s" in res.stdout
    line = res.stdout.strip().splitlines()[-1]
    assert line.startswith("per control period:") and "plant (10 RK4 steps)" in line
    times = [float(w) for w in re.findall(r"([0-9.]+) us", line)]
    assert len(times) == 7 and all(t >= 0.0 for t in times)
    assert times[-1] == pytest.approx(sum(times[:-1]), abs=0.35)  # parts (rounded) add up
    assert cli("bench", "sim", "--repeat", "0").returncode == 2


def test_breakdown_replays_the_run_exactly(paper):
    """The component replay repeats the run's arithmetic (it refuses to time anything else)."""
    run = run_scenario(paper, duration=3.0)
    b = breakdown(run)
    assert b.steps == 300 and b.substeps == 10
    assert min(b.plant_us, b.controller_us, b.command_us, b.reference_us) > 0.0
    run.result.series["mu_u"][150] += 1e-9  # a run the replay cannot reproduce
    with pytest.raises(RuntimeError, match="did not reproduce"):
        breakdown(run)
