"""Campaigns: validated specs, results that depend only on the spec (not on workers, chunks or a
Dask cluster), runs that reproduce with ``auv-ftc sim``, no run lost to a dead worker or to
Ctrl-C.
"""

from __future__ import annotations

import csv
import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
import yaml

from auv_ftc_ros.apps.campaign.batch_engine import simulate_scenarios
from auv_ftc_ros.apps.campaign.engine import rerun_errors
from auv_ftc_ros.apps.campaign.rows import run_scenario
from auv_ftc_ros.apps.campaign.runner import Execution, kept_errors, run_campaign
from auv_ftc_ros.apps.campaign.spec import CampaignSpec, yaml_value
from auv_ftc_ros.core.metrics import tracking_error
from auv_msgs_py.params import ScenarioError

SPEC = {
    "scenario": "paper",
    "duration": 6.0,
    "runs": 30,
    "seed": 7,
    "set": ["actuator_channel.fault.u.start=3.0"],
    "converge_tol": 1.0,
    "converge_window": [5.0, 6.0],
    "chunk_size": 4,
    "vary": {
        "start_offset": {
            "distance": {"loguniform": [1.0, 20.0]},
            "bearing": {"uniform": [0.0, 6.283185307179586]},
            "heading": {"uniform": [-3.141592653589793, 3.141592653589793]},
        },
        "actuator_channel.fault.u.loe": {"uniform": [0.5, 1.0]},
        "controller.k21[0]": {"uniform": [4.0, 8.0]},
    },
}


def write_spec(path: Path, **changes) -> Path:
    path.write_text(yaml.safe_dump(SPEC | changes, sort_keys=False))
    return path


def cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "auv_ftc_ros.apps.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def rows(out: Path, drop=()) -> list[dict[str, str]]:
    with (out / "runs.csv").open() as f:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The campaign computed once, locally with two workers: what every other way must give."""
    out = tmp_path_factory.mktemp("campaign") / "ref"
    run_campaign(CampaignSpec.from_dict(SPEC), out, Execution(workers=2))
    return out


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"runz": 3}, "unknown campaign key.*runz"),
        ({"runs": 0}, r"campaign\.runs = 0 is outside \[1, None\]"),
        ({"runs": 2.5}, r"campaign\.runs must be an integer"),
        ({"variant": "fast"}, r"campaign\.variant must be one of paper, practical"),
        ({"duration": 0}, r"campaign\.duration must be > 0 s"),
        ({"converge_window": [20.0, 10.0]}, r"converge_window must be \[start, end\]"),
        ({"set": "controller.k21=1"}, r"campaign\.set must be a list of strings"),
        ({"vary": {"controller.k21[0]": {"gauss": [1, 2]}}}, "unknown distribution 'gauss'"),
        ({"vary": {"controller.k21[0]": {"uniform": [3.0, 1.0]}}}, "low <= high"),
        ({"vary": {"controller.k21[0]": {"loguniform": [0.0, 1.0]}}}, "0 < low"),
        ({"vary": {"plant.dt": {"uniform": [0.001, 0.002]}}}, "plant.dt is structural"),
        ({"vary": {"actuator_channel.quantizer.type": {"choice": ["none"]}}}, "structural"),
        (
            {"vary": {"controller.k2l[0]": {"uniform": [1, 2]}}},
            r"unknown parameter.*k2l \(did you mean k2\d\?\)",
        ),
        ({"vary": {"controller.k21": {"uniform": [1, 2]}}}, r"vary one element"),
        ({"vary": {"controller.k21[5]": {"uniform": [1, 2]}}}, "no element 5"),
        (
            {"vary": {"a.b": {"grid": [1, 2]}, "controller.k21[0]": {"uniform": [1, 2]}}},
            "grid entries cannot mix",
        ),
        ({"converge_window": [8.0, 20.0]}, "ends after the runs"),
        ({"set": ["controller.k22=[0.4, 0.6]"]}, r"condition \(51\)"),
        ({"controller": "pid"}, "unknown controller 'pid'; installed: fxtnn"),
        ({"converge_tol_for": {"pid": 0.5}}, "converge_tol_for maps controllers"),
        ({"converge_tol_for": {"los_pid": -1.0}}, r"converge_tol_for\.los_pid = -1\.0 is outside"),
    ],
)
def test_a_bad_spec_is_refused_with_the_reason_and_nothing_written(tmp_path, changes, match):
    spec = write_spec(tmp_path / "spec.yaml", **changes)
    res = cli("campaign", str(spec), "--out", str(tmp_path / "out"))
    assert res.returncode == 2, res.stderr
    assert re.search(match, res.stderr), res.stderr
    assert not (tmp_path / "out").exists()


def test_values_are_written_so_that_yaml_reads_them_back():
    for v in (1e-05, 2.5, 1e300, -0.0, 3, True, [1e-07, 2.0]):
        text = yaml_value(v)
        assert yaml.safe_load(text) == v and type(yaml.safe_load(text)) is type(v), text


def test_a_grid_is_a_full_factorial_sweep():
    spec = CampaignSpec.from_dict(
        SPEC
        | {
            "runs": 1,
            "vary": {
                "controller.k21[0]": {"grid": [4.0, 6.0]},
                "actuator_channel.fault.u.bias": {"grid": [0.0, 10.0, 20.0]},
            },
        }
    )
    assert spec.runs == 6
    combos = {tuple(spec.draws(i).values()) for i in range(6)}
    assert combos == {(a, b) for a in (4.0, 6.0) for b in (0.0, 10.0, 20.0)}


def test_a_refused_draw_is_recorded_with_its_reason(tmp_path):
    spec = CampaignSpec.from_dict(
        SPEC | {"runs": 8, "vary": {"actuator_channel.fault.u.loe": {"uniform": [-0.5, 0.5]}}}
    )
    summary = run_campaign(spec, tmp_path / "c", Execution(workers=1))
    got = rows(tmp_path / "c")
    refused = [r for r in got if r["refused"]]
    assert summary["refused"] == len(refused) > 0 and len(got) == 8
    assert all("loe" in r["refused"] and r["converged"] == "false" for r in refused)


def test_every_run_reproduces_with_auv_ftc_sim(reference, tmp_path):
    """The ``set`` recorded for a run, given to ``auv-ftc sim``, gives the same metrics
    (<= 1e-9 relative) and the same trajectory (<= 1e-6 m); the worst runs' figure re-runs
    them (on two processes) to the same error, bit for bit.
    """
    spec = CampaignSpec.from_dict(SPEC)
    table = rows(reference)
    spin = max(table, key=lambda r: float(r["peak_yaw_rate_rad_s"]))
    picks = [table[0], table[17], spin]
    batch = simulate_scenarios(
        [run_scenario(spec, json.loads(r["set"])) for r in picks], record=True
    )
    reruns = rerun_errors(spec, [json.loads(r["set"]) for r in picks], workers=2)
    for i, row in enumerate(picks):
        sets = [a for s in json.loads(row["set"]) for a in ("--set", s)]
        out = tmp_path / f"run{row['run']}"
        res = cli(
            "sim",
            "--scenario",
            "paper",
            "--duration",
            str(SPEC["duration"]),
            *sets,
            "--no-figures",
            "--out",
            str(out),
        )
        assert res.returncode == 0, res.stderr
        m = json.loads((out / "metrics.json").read_text())
        for key in (
            "rms_error_m",
            "settle_time_s",
            "max_error_post_fault_m",
            "peak_surge_speed_m_s",
            "peak_yaw_rate_rad_s",
        ):
            want, got = m[key], row[key]
            assert (want is None and got == "") or float(got) == pytest.approx(want, rel=1e-9)
        assert int(row["quantizer_switches.u"]) == m["quantizer_switches"]["u"]
        s = np.load(out / "timeseries.npz")
        for key in ("x", "y"):
            assert np.max(np.abs(s[key] - batch.result.series[i][key])) <= 1e-6
        assert np.array_equal(reruns[i][0], s["t"])
        assert np.array_equal(reruns[i][1], tracking_error(s))
    assert float(spin["peak_yaw_rate_rad_s"]) > 3.0  # a spinning start among them


def test_each_chunk_keeps_its_worst_runs_error_for_the_figure(tmp_path):
    """The worst runs' figure re-runs nothing: each chunk keeps the error series of its ten
    worst runs, the campaign's ten worst are among them, and each equals its run re-run alone
    (the same times, the error within 1e-6 m).
    """
    spec = CampaignSpec.from_dict(SPEC | {"chunk_size": 15})
    summary = run_campaign(spec, tmp_path / "c", Execution(workers=1))
    kept = kept_errors(tmp_path / "c")
    assert len(kept) == 20  # ten of each chunk's fifteen
    worst = [w["run"] for w in summary["worst"]]
    assert len(worst) == 10 and set(worst) <= set(kept)
    picks = summary["worst"][:2]
    for w, (t, err) in zip(picks, rerun_errors(spec, [w["set"] for w in picks]), strict=True):
        assert np.array_equal(kept[w["run"]][0], t)
        assert np.max(np.abs(kept[w["run"]][1] - err)) <= 1e-6


def test_the_results_depend_only_on_the_spec(reference, tmp_path):
    """One worker, the scalar engine, another chunk size: the same runs.csv."""
    spec = CampaignSpec.from_dict(SPEC)
    run_campaign(spec, tmp_path / "one", Execution(workers=1, engine="scalar"))
    assert rows(tmp_path / "one") == rows(reference)
    other = CampaignSpec.from_dict(SPEC | {"chunk_size": 7})
    run_campaign(other, tmp_path / "seven", Execution(workers=2))
    assert rows(tmp_path / "seven", drop=("chunk",)) == rows(reference, drop=("chunk",))


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """A real Dask cluster on localhost: ``dask scheduler`` and two ``dask worker`` processes."""
    bindir = Path(sys.executable).parent
    where = tmp_path_factory.mktemp("dask")
    info = where / "scheduler.json"
    procs = [
        subprocess.Popen(
            [
                bindir / "dask",
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(info),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    deadline = time.monotonic() + 60
    while not info.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    address = json.loads(info.read_text())["address"]
    for i in range(2):
        procs.append(
            subprocess.Popen(
                [
                    bindir / "dask",
                    "worker",
                    "--scheduler-file",
                    str(info),
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--name",
                    f"w{i}",
                ],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
    from distributed import Client

    with Client(address, timeout="30s") as client:
        client.wait_for_workers(2, timeout=60)
    yield address, procs
    for p in procs:
        p.terminate()
    for p in procs:  # a dask worker's graceful close takes seconds; the cluster is ours
        try:
            p.wait(timeout=2)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=30)


def test_a_dask_cluster_gives_the_same_runs(reference, tmp_path, dask_cluster):
    address, _ = dask_cluster
    spec = write_spec(tmp_path / "spec.yaml")
    res = cli(
        "campaign", str(spec), "--out", str(tmp_path / "d"), "--scheduler", address, "--no-figures"
    )
    assert res.returncode == 0, res.stderr
    assert rows(tmp_path / "d") == rows(reference)
    assert json.loads((tmp_path / "d" / "summary.json").read_text())["execution"] == "dask"


def test_a_scorecard_on_the_dask_cluster_gives_the_local_numbers(tmp_path, dask_cluster):
    """The scorecard's cells go through the same chunk tasks (runner.run_tasks) on Dask."""
    mini = Path(__file__).with_name("scorecard_mini.yaml")
    args = ["scorecard", "--controller", "fxtnn", "--compare", "baseline", "--battery", str(mini)]
    args += ["--cells", "near"]
    res = cli(*args, "--out", str(tmp_path / "local"), "--workers", "2")
    assert res.returncode == 0, res.stderr
    res = cli(*args, "--out", str(tmp_path / "dask"), "--scheduler", dask_cluster[0])
    assert res.returncode == 0, res.stderr
    local, dask = (
        json.loads((tmp_path / d / "scorecard.json").read_text()) for d in ("local", "dask")
    )
    assert dask["run"]["execution"] == "dask" and local["run"]["execution"] == "local"
    assert dask["cells"] == local["cells"] and dask["totals"] == local["totals"]


def _wait_for_chunks(out: Path, proc: subprocess.Popen[str], n: int) -> None:
    log = out / "chunks" / "done.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        if log.exists() and len(log.read_text().splitlines()) >= n:
            return
        time.sleep(0.05)
    raise AssertionError("no chunk finished")


def _done(out: Path) -> list[int]:
    lines = (out / "chunks" / "done.jsonl").read_text().splitlines()
    return [json.loads(line)["chunk"] for line in lines]


@pytest.mark.parametrize("where", ["local", "dask"])
def test_a_killed_worker_loses_no_run(reference, tmp_path, dask_cluster, where):
    # the reference's first 14 runs (a run's draws depend on the seed and its index only), in 7
    # chunks: work is left when the first is done, and the test costs half the campaign
    runs = 14
    spec = write_spec(tmp_path / "spec.yaml", chunk_size=2, runs=runs)
    out = tmp_path / "c"
    extra = ["--scheduler", dask_cluster[0]] if where == "dask" else ["--workers", "2"]
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "auv_ftc_ros.apps.cli",
            "campaign",
            str(spec),
            "--out",
            str(out),
            "--no-figures",
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait_for_chunks(out, proc, 1)
        if where == "local":
            victim = psutil.Process(proc.pid).children()[0]
        else:  # a dask worker process (its nanny starts a new one)
            victim = next(c for p in dask_cluster[1][1:] for c in psutil.Process(p.pid).children())
        victim.send_signal(signal.SIGKILL)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    got = rows(out, drop=("chunk",))
    assert [r["run"] for r in got] == [str(i) for i in range(runs)]  # every run, once
    assert got == rows(reference, drop=("chunk",))[:runs]


def test_resume_after_ctrl_c_computes_each_chunk_once(reference, tmp_path):
    # 15 chunks, so Ctrl-C after the first finds work left even when the machine is loaded;
    # with 8, the campaign was seen twice to end with exit 0 under load (the message says how
    # many chunks were done when the signal went out, should it happen again)
    spec = write_spec(tmp_path / "spec.yaml", chunk_size=2)
    out = tmp_path / "c"
    cmd = [
        sys.executable,
        "-m",
        "auv_ftc_ros.apps.cli",
        "campaign",
        str(spec),
        "--out",
        str(out),
        "--no-figures",
        "--workers",
        "2",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for_chunks(out, proc, 1)
    at_signal = len(_done(out))
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, f"{at_signal} of 15 chunks done at Ctrl-C; {err}"
    first = _done(out)
    assert 1 <= len(first) < 15 and not (out / "runs.csv").exists()
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and "--resume" in res.stderr  # not silently restarted
    res = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    done = _done(out)
    assert sorted(done) == list(range(15)) and done[: len(first)] == first  # none twice
    assert rows(out, drop=("chunk",)) == rows(reference, drop=("chunk",))


def test_spec_errors_are_scenario_errors():
    with pytest.raises(ScenarioError, match=r"campaign\.seed = -1 is outside"):
        CampaignSpec.from_dict(SPEC | {"seed": -1})


def test_a_controller_can_have_its_own_tolerance():
    """``converge_tol_for`` (what ``--compare`` campaigns use for LOS-PID's ripple)."""
    doc = SPEC | {"converge_tol": 0.2, "converge_tol_for": {"los_pid": 0.5}}
    assert CampaignSpec.from_dict(doc).converge_tol == 0.2  # the scenario's fxtnn
    assert CampaignSpec.from_dict(doc | {"controller": "los_pid"}).converge_tol == 0.5


def test_set_and_seed_from_the_command_line_are_part_of_the_spec(tmp_path):
    """``auv-ftc campaign --set/--seed``: appended / replaced before validation, and what the
    runs and ``spec.yaml`` say.
    """
    path = write_spec(tmp_path / "spec.yaml")
    spec = CampaignSpec.load(path, ["controller.k11=[3.0, 3.0]"], seed=11)
    assert spec.fixed == [*SPEC["set"], "controller.k11=[3.0, 3.0]"] and spec.seed == 11
    assert spec.source["seed"] == 11 and spec.source["set"][-1] == "controller.k11=[3.0, 3.0]"
    assert spec.base_scenario().params("controller").get("k11") == [3.0, 3.0]
    assert spec.draws(0) != CampaignSpec.load(path).draws(0)  # another seed, other draws
    with pytest.raises(ScenarioError, match=r"condition \(51\)"):
        CampaignSpec.load(path, ["controller.k22=[0.4, 0.6]"])
