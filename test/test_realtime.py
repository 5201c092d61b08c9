"""Real-time scheduling for the real-time graph (auv_msgs_py/realtime.py): asked for in
``--mode realtime`` and recorded, refused with its reason where the system does not permit it
(the run going on as before), never in lock-step, and bounded when a node is stuck in a loop.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

from conftest import fresh_domain

RT_NODES = ("plant", "actuator_channel", "controller", "reference")


def _fifo_permitted() -> bool:
    """Whether this machine lets a process of this user ask for SCHED_FIFO (root here)."""
    chrt = shutil.which("chrt")
    return chrt is not None and subprocess.run([chrt, "-f", "1", "true"]).returncode == 0


def _sil(out, *args: str, prefix: tuple[str, ...] = ()) -> subprocess.CompletedProcess[str]:
    cmd = [*prefix, sys.executable, "-m", "auv_ftc_ros.apps.cli", "sil", "--out", str(out)]
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    return subprocess.run(
        [*cmd, "--no-figures", *args], env=env, capture_output=True, text=True, timeout=300
    )


def test_a_real_time_run_asks_for_fifo_and_records_what_it_got(tmp_path):
    res = _sil(tmp_path, "--mode", "realtime", "--duration", "2", "--cpus", "0,1")
    assert res.returncode == 0, res.stderr
    m = json.loads((tmp_path / "metrics.json").read_text())
    sched = m["scheduling"]
    events = [
        e for e in json.loads((tmp_path / "events.json").read_text()) if e["kind"] == "realtime"
    ]
    assert sorted(e["node"].lstrip("/") for e in events) == sorted(RT_NODES)  # once per node
    assert sched["recorder"]["policy"] == "SCHED_OTHER"  # off the path, at normal priority
    priorities = [sched[n]["priority"] for n in RT_NODES]
    if _fifo_permitted():
        assert all(sched[n]["policy"] == "SCHED_FIFO" for n in RT_NODES), sched
        assert priorities == sorted(priorities, reverse=True) == [49, 48, 47, 46]
        assert all(sched[n]["memory_locked"] and not sched[n]["refused"] for n in RT_NODES)
    else:  # said, with the reason, and the run went on
        assert all("SCHED_FIFO" in sched[n]["refused"] for n in RT_NODES), sched


@pytest.mark.skipif(shutil.which("setpriv") is None, reason="needs util-linux setpriv")
def test_without_the_privilege_the_run_completes_and_says_once_what_was_refused(tmp_path):
    drop = ("setpriv", "--bounding-set=-sys_nice,-ipc_lock", "--inh-caps=-sys_nice,-ipc_lock", "--")
    res = _sil(tmp_path, "--mode", "realtime", "--duration", "2", prefix=drop)
    assert res.returncode == 0, res.stderr
    for node in RT_NODES:
        said = [line for line in res.stderr.splitlines() if f"/{node}: real time refused" in line]
        assert len(said) == 1, res.stderr
        assert "SCHED_FIFO" in said[0] and "EPERM" in said[0] and "mlockall" in said[0]
        log = (tmp_path / "logs" / f"{node}.log").read_text()
        assert log.count("real time: SCHED_OTHER") == 1, log
    sched = json.loads((tmp_path / "metrics.json").read_text())["scheduling"]
    assert all(sched[n]["policy"] == "SCHED_OTHER" for n in RT_NODES)
    assert "Traceback" not in res.stderr


def test_lock_step_refuses_real_time_scheduling_before_anything_runs(tmp_path):
    res = _sil(tmp_path, "--duration", "1", "--set", "plant.realtime.enabled=true")
    assert res.returncode == 2, res.stderr
    assert "plant.realtime.enabled in lock-step" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "logs").exists()  # no process started


@pytest.mark.skipif(not _fifo_permitted(), reason="the machine permits no SCHED_FIFO")
def test_a_process_stuck_in_a_loop_at_real_time_priority_is_demoted():
    """RLIMIT_RTTIME: after half a second of real-time CPU without blocking, SIGXCPU drops the
    process to SCHED_OTHER (bounded: it never holds a core for long).
    """
    code = textwrap.dedent(
        """
        import os, time
        from auv_msgs_py.realtime import DEMOTED, apply_realtime
        got = apply_realtime(1, False, "")
        assert got.policy == "SCHED_FIFO", got
        end = time.monotonic() + 3.0
        while time.monotonic() < end and not DEMOTED:
            pass  # stuck, never blocking
        print(os.sched_getscheduler(0) == os.SCHED_OTHER, bool(DEMOTED))
        """
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["True", "True"], res.stdout
    assert "SIGXCPU" in res.stderr


def test_the_cgroups_real_time_budget_is_read_where_the_kernel_keeps_one(tmp_path):
    """A container on a cgroup-v1 kernel with RT group scheduling has a budget of 0: the refusal
    then says that (its capabilities are not the reason).
    """
    from auv_msgs_py.realtime import rt_budget_us

    proc = tmp_path / "cgroup"
    proc.write_text("9:name=systemd:/docker/abc\n4:cpu,cpuacct:/docker/abc\n")
    (tmp_path / "cpu" / "docker" / "abc").mkdir(parents=True)
    (tmp_path / "cpu" / "docker" / "abc" / "cpu.rt_runtime_us").write_text("0\n")
    assert rt_budget_us(str(proc), str(tmp_path / "cpu")) == 0
    assert rt_budget_us(str(proc), str(tmp_path / "nowhere")) is None  # cgroup v2: not kept


@pytest.mark.skipif(not _fifo_permitted(), reason="the machine permits no SCHED_FIFO")
def test_the_launch_files_real_time_nodes_run_at_fifo_with_memory_locked(tmp_path, monkeypatch):
    # what `ros2 launch auv_ftc_ros sil.launch.py mode:=realtime` starts (launch_ros is not on
    # PyPI: its actions are stand-ins here, the processes are real), read from the kernel
    from importlib.metadata import entry_points

    import yaml

    from auv_msgs_py.realtime import DEFAULT_PRIORITIES
    from test_yaml_numbers import _launch_module

    launch = _launch_module(monkeypatch)
    config = tmp_path / "paper.yaml"
    shutil.copy(
        os.path.join(os.path.dirname(__file__), "..", "src", "auv_ftc_ros", "config", "paper.yaml"),
        config,
    )
    context = {"params_file": str(config), "mode": "realtime", "namespace": "", "local": "true"}
    nodes = launch._nodes(context)
    scripts = entry_points(group="console_scripts")
    domain = str(fresh_domain())
    procs = {}
    try:
        for n in nodes:
            params = tmp_path / f"{n['name']}.yaml"
            params.write_text(yaml.safe_dump({n["name"]: {"ros__parameters": n["parameters"][0]}}))
            module = scripts[n["executable"]].value.split(":")[0]
            env = dict(os.environ, ROS_DOMAIN_ID=domain, **n["additional_env"])
            procs[n["name"]] = subprocess.Popen(
                [sys.executable, "-m", module, "--ros-args", "--params-file", str(params)],
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
        got = {}
        for name, proc in procs.items():
            for _ in range(300):  # the node asks once it is built, before it spins
                policy = os.sched_getscheduler(proc.pid)
                status = open(f"/proc/{proc.pid}/status").read()
                locked = int(status.split("VmLck:")[1].split()[0])
                if (policy == os.SCHED_FIFO and locked > 0) or proc.poll() is not None:
                    break
                subprocess.run(["sleep", "0.1"])
            got[name] = (policy, os.sched_getparam(proc.pid).sched_priority, locked)
    finally:
        for proc in procs.values():
            proc.terminate()
        logs = {name: proc.communicate(timeout=30)[0] for name, proc in procs.items()}
    for name, (policy, priority, locked) in got.items():
        assert policy == os.SCHED_FIFO, (name, got, logs[name][-2000:])
        assert priority == DEFAULT_PRIORITIES[name], got
        assert locked > 0, (name, got)  # kB of locked memory (mlockall)
