"""The node graph across real OS processes and real DDS: equivalence, live faults, fail-safe."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from auv_ftc_ros.builders.offline import configure, run_offline
from auv_ftc_ros.builders.recording.bag import read_bag
from auv_ftc_ros.builders.scenario import Scenario
from auv_msgs_py import contract
from auv_msgs_py.cdr import unpack_wrench
from conftest import (
    fresh_domain,
    graph_node_names,
    long_sil_run,
    wait_recorded_past,
    wait_simulated,
)
from test_fault_time import assert_live_fault_measured


def env_for(domain: int) -> dict[str, str]:
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def test_the_shared_sil_run_is_complete(shared_sil_run):
    """The run the bag and equivalence tests read: exit 0 with metrics.json and timeseries.npz
    (else this test fails with the launcher's message and the tail of every node log).
    """
    assert not shared_sil_run.problem, shared_sil_run.problem


def test_lockstep_reproduces_the_offline_time_series(sil_run, paper):
    """Bit for bit, every sample and every signal: nothing lost, duplicated or reordered."""
    tmp_path = sil_run
    sil = np.load(tmp_path / "timeseries.npz")
    off = run_offline(configure(paper, duration=3.0)).result.series
    assert len(sil["t"]) == len(off["t"]) == 300
    assert set(off) <= set(sil.files)
    worst = {k: float(np.max(np.abs(sil[k] - off[k]))) for k in off}
    assert max(worst.values()) <= 1e-9, worst
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert (
        m["quantizer_switches"]
        == run_offline(configure(paper, duration=3.0)).metrics["quantizer_switches"]
    )
    assert m["node_exit_codes"] == {
        "plant": 0,
        "reference": 0,
        "actuator_channel": 0,
        "controller": 0,
    }
    for node in ("plant", "reference", "actuator_channel", "controller"):
        assert (tmp_path / "logs" / f"{node}.log").exists()
    # each process's CPU while the plant ran, per sample (bench sil prints it): every process
    # of the graph (/proc counts in clock ticks: a short run's node may show none, the graph
    # not)
    cpu = m["cpu_us_per_sample"]
    assert set(cpu) == {*m["node_exit_codes"], "recorder"}, cpu
    assert all(v >= 0.0 for v in cpu.values()) and sum(cpu.values()) > 0.0, cpu


def _check_set(p: subprocess.Popen[str]) -> None:
    """An ``auv-ftc param set`` process ends saying it set the parameter."""
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0 and "Set parameter successful" in out, err


def test_fault_injected_live_with_param_set(tmp_path):
    """Set a fault on the running graph, acting from now on (``fault.u.start`` 0); the run is
    long enough for any machine speed, and is stopped with Ctrl-C once a simulated second has
    passed with the fault (the time series come from the bag either way).
    """
    env = env_for(fresh_domain())
    healthy = (
        "--set",
        "actuator_channel.fault.u.enabled=false",
        "--set",
        "actuator_channel.fault.r.enabled=false",
    )
    with long_sil_run(tmp_path, "--no-figures", *healthy, env=env) as proc:
        time.sleep(1.0)

        def cli(*args: str) -> subprocess.Popen[str]:
            return subprocess.Popen(
                [sys.executable, "-m", "auv_ftc_ros.apps.cli", "param", *args, "--timeout", "30"],
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )

        # the fault's values at once (separate processes, as users would), then it is enabled
        sets = [
            cli("set", "/actuator_channel", name, value)
            for name, value in (
                ("fault.u.loe", "0.5"),
                ("fault.u.bias", "20.0"),
                ("fault.u.start", "0.0"),  # the scenario's 40 s may be ahead or behind: now
            )
        ]
        typo = cli("get", "/actuator_channel", "fault.u.lo")
        for p in sets:
            _check_set(p)
        _check_set(cli("set", "/actuator_channel", "fault.u.enabled", "true"))
        _, err = typo.communicate(timeout=60)
        assert typo.returncode == 2, err
        assert "unknown parameter `fault.u.lo` on /actuator_channel" in err
        assert "did you mean fault.u.loe" in err
        # samples with the fault, in the recorder (which may lag the graph) before the Ctrl-C
        wait_recorded_past(env, lambda values: values["gamma_u"] < 1.0)
        assert proc.poll() is None, f"the run ended before the fault was set: {proc.communicate()}"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=180)
    assert proc.returncode == 130, err
    s = np.load(tmp_path / "timeseries.npz")
    g, chi, tau, tf = s["gamma_u"], s["chi_u"], s["tau_u"], s["tau_f_u"]
    k = int(np.argmax(g < 1.0))
    assert 0 < k < len(g) - 1, "the fault never took effect"
    assert np.all(g[:k] == 1.0) and np.all(chi[:k] == 0.0) and np.all(tau[:k] == tf[:k])
    assert np.all(g[k:] == 0.5) and np.all(chi[k:] == 20.0)
    assert np.array_equal(tau, g * tf + chi)  # eq. (10), sample by sample, from the next step on
    assert s["gamma_r"].min() == 1.0  # the other channel is untouched
    # measured as a fault from the sample the channel first applied it to (its truth's)
    assert_live_fault_measured(tmp_path, float(s["t"][k]))


def test_killing_the_controller_fails_safe_and_names_it(tmp_path):
    with long_sil_run(tmp_path, env=env_for(fresh_domain())) as proc:
        time.sleep(1.0)
        pid = json.loads((tmp_path / "pids.json").read_text())["controller"]
        killed_at = time.time()
        os.kill(pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert "node 'controller' died" in err and "SIGKILL" in err
    events = json.loads((tmp_path / "events.json").read_text())
    failsafe = [e for e in events if e["kind"] == "failsafe"]
    assert failsafe, events
    assert "stale" in failsafe[0]["message"]
    # the first sample the dead controller left unanswered is the one the channel answered
    # with the fail-safe: nothing else was applied in between. The channel's record of what it
    # applied is its quantized command: the recorder can miss the killed writer's last command
    # (delivered to the channel, not yet to the recorder). (How soon after the kill it failed
    # safe is the channel's steady-clock failsafe.timeout plus how late a loaded host runs its
    # watchdog and tells the launcher: the host's speed, so not asserted here.)
    quantized = read_bag(tmp_path / "bag").raw[contract.resolve(contract.QUANTIZED.name)]
    applied = [unpack_wrench(d)[0] for d in quantized]
    last = max(applied)
    assert round(float(failsafe[0]["t"]) * 1e9) == last + 10_000_000
    # the record ends there or earlier: the killed writer's last commands in flight to the
    # recorder may be lost (one, and two, seen here), never one the channel did not apply
    series = np.load(tmp_path / "timeseries.npz")
    assert round(float(series["t"][-1]) * 1e9) <= last
    assert failsafe[0]["wall_time"] > killed_at
    codes = next(e for e in events if e["kind"] == "stopped")["exit_codes"]
    assert codes["controller"] == -signal.SIGKILL


def test_ctrl_c_shuts_the_graph_down_cleanly(tmp_path):
    env = env_for(fresh_domain())
    with long_sil_run(tmp_path, "--no-figures", env=env) as proc:
        wait_simulated(env, 1.5)
        graph = ("plant", "reference", "actuator_channel", "controller", "recorder")
        names = graph_node_names(env, graph)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    # each node of the graph once, as `ros2 node list` shows it, and no helper node beside it
    # (the pinned readers are the nodes' own)
    assert len(names) == len(set(names)), names
    assert sorted(n for n in names if n in graph) == sorted(graph), names
    assert not [n for n in names if n not in graph and n.startswith(graph)], names
    pids = json.loads((tmp_path / "pids.json").read_text())
    for name in ("plant", "reference", "actuator_channel", "controller", "recorder"):
        assert (
            not Path(f"/proc/{pids[name]}").exists()
            or "zombie" in Path(f"/proc/{pids[name]}/status").read_text().lower()
        ), f"{name} still running"
    for log in (tmp_path / "logs").glob("*.log"):  # a clean teardown leaves no error behind
        text = log.read_text()
        assert "Traceback" not in text and "context is invalid" not in text, log.name
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["exit_code"] == 130 and m["simulated_s"] > 1.0 and m["bag_truncated"] is False
    assert m["deadline_misses"] == 0  # the plant's last report, though it never said "finished"
    assert (tmp_path / "bag" / "metadata.yaml").is_file()  # the recorder closed the bag


def test_two_namespaced_graphs_share_a_domain(tmp_path):
    """Two vehicles at once on one ROS_DOMAIN_ID: each graph equals its own offline run bit for
    bit, and its bag holds only its own namespace's topics and clock.
    """
    env = env_for(fresh_domain())
    runs = {"auv1": ("paper", 2.0), "auv2": ("line", 2.5)}
    procs = {
        ns: subprocess.Popen(
            [
                sys.executable,
                "-m",
                "auv_ftc_ros.apps.cli",
                "sil",
                "--scenario",
                scn,
                "--duration",
                str(dur),
                "--namespace",
                ns,
                "--no-figures",
                "--out",
                str(tmp_path / ns),
            ],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for ns, (scn, dur) in runs.items()
    }
    for ns, p in procs.items():
        _, err = p.communicate(timeout=240)
        assert p.returncode == 0, (ns, err)
    for ns, (scn, dur) in runs.items():
        sil = np.load(tmp_path / ns / "timeseries.npz")
        off = run_offline(configure(Scenario.load(scn), duration=dur)).result.series
        assert len(sil["t"]) == len(off["t"]) == round(dur / 0.01)
        for k in off:
            assert np.array_equal(sil[k], off[k]), (ns, k)
        topics = set(read_bag(tmp_path / ns / "bag").raw)
        assert f"/{ns}/clock" in topics and "/clock" not in topics
        # The global topics are recorded when a sample arrives after discovery (a node's
        # start-up parameter events may come first): allowed, not required.
        assert {t for t in topics if not t.startswith(f"/{ns}/")} <= {
            "/parameter_events",
            "/rosout",
        }
        m = json.loads((tmp_path / ns / "metrics.json").read_text())
        assert m["scenario"] == scn and m["exit_code"] == 0


def test_lockstep_with_an_impaired_link_and_low_cost_navigation_equals_the_offline_run(tmp_path):
    """Loss 20 %, delay 30 ms, jitter, duplicates and reordering, and the low-cost navigation,
    seeds fixed: the node graph makes the same link decisions and the same navigation errors as
    ``auv-ftc sim``, sample for sample and signal for signal (one graph run for both: each
    bring-up costs the suite about 8 s).
    """
    sets = [
        "actuator_channel.link.loss=0.2",
        "actuator_channel.link.delay=0.03",
        "actuator_channel.link.jitter=0.02",
        "actuator_channel.link.duplicate=0.1",
        "actuator_channel.link.reorder=0.1",
        "actuator_channel.link.seed=5",
        "plant.navigation.preset=low_cost",
        "plant.navigation.seed=11",
    ]
    out = tmp_path / "run"
    args = [a for s in sets for a in ("--set", s)]
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "auv_ftc_ros.apps.cli",
            "sil",
            "--duration",
            "3",
            "--out",
            str(out),
            "--no-figures",
            *args,
        ],
        env=env_for(fresh_domain()),
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert res.returncode == 0, res.stderr
    sil = np.load(out / "timeseries.npz")
    off = run_offline(configure(Scenario.load("paper"), None, None, 3.0, sets))
    assert len(sil["t"]) == len(off.result.series["t"]) == 300
    assert set(sil.files) == set(off.result.series)  # the truth and nav_x ... nav_r
    for k, v in off.result.series.items():
        assert np.array_equal(sil[k], v), k  # bit for bit
    assert np.max(np.abs(sil["nav_x"] - sil["x"])) > 0.5  # the controller read the fixes
    m = json.loads((out / "metrics.json").read_text())
    assert m["link"] == off.metrics["link"] and m["link"]["lost"] > 0 and m["link"]["late"] > 0
    assert m["navigation_error_rms"] == off.metrics["navigation_error_rms"]
    assert m["navigation_error_rms"]["x"] > 0.5
