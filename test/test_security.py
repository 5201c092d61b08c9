"""Source pinning (docs/security.md): a stray publisher joins the domain of a running graph and
floods the command topics with forged, correctly stamped commands; the graph applies none of
them and says who it was.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from auv_ftc_ros.builders.offline import configure, run_offline
from auv_ftc_ros.builders.scenario import Scenario
from conftest import fresh_domain, long_sil_run, on_domain, wait_simulated

HERE = Path(__file__).parent


def _run_intruder_until_dropped(env: dict[str, str], readers: set[str]) -> None:
    """Start the intruder, wait until each of ``readers`` counts foreign samples it dropped
    (``foreign_samples`` in its diagnostics, published again whenever its counts change: a
    level, not the one-off report, which a watcher can miss) and the recorder has put forged
    samples of each command topic into the bag (its per-topic counts, every 0.25 s), then a
    simulated half second more of forged samples; the intruder is killed on the way out.
    """
    from auv_msgs_py import contract as c
    from auv_msgs_py.node_tools import subscription

    dropping: set[str] = set()
    # the recorder discovers a stranger on its own, and niced it may be seconds after the
    # channel and the plant (CI saw a run stopped with both dropping and none in the bag)
    evidence = {c.resolve(t.name) + c.FOREIGN for t in c.COMMAND_TOPICS}
    readers = readers | {c.resolve(c.RECORDER)}

    def on_diag(msg) -> None:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            dropped = values.get("foreign_samples", "0")
            if dropped.isdigit() and int(dropped) > 0 and st.name != c.resolve(c.RECORDER):
                dropping.add(st.name)
            if all(values.get(t, "0").isdigit() and int(values.get(t, "0")) > 0 for t in evidence):
                dropping.add(st.name)

    stray = subprocess.Popen(
        [sys.executable, str(HERE / "stray_publisher.py")],
        env=dict(env, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    try:
        with on_domain(env, "security_watcher") as watcher:
            subscription(watcher.node, c.DIAGNOSTICS, on_diag, raw=False)
            watcher.spin_until(
                lambda: readers <= dropping, 120, lambda: f"only {dropping} dropped samples"
            )
        wait_simulated(env, 0.5)  # forged samples after that, too
    finally:
        stray.kill()
        stray.communicate()


def _no_shared_memory(out: Path) -> None:
    """No process of the graph in ``out`` runs Fast DDS's shared-memory transport, every one
    its UDP (auv_msgs_py/transport.py); Fast DDS names its receive threads by transport and
    port (``dds.udp.7410``, ``dds.shm.N``).
    """
    pids = json.loads((out / "pids.json").read_text())
    for node, pid in pids.items():
        if node == "domain_id":
            continue
        threads = {(t / "comm").read_text().strip() for t in Path(f"/proc/{pid}/task").iterdir()}
        assert any(t.startswith("dds.udp.") for t in threads), (node, threads)
        assert not any(t.startswith("dds.shm.") for t in threads), (node, threads)


def test_a_stray_commander_changes_nothing_and_is_named(tmp_path):
    # The intruder joins the running graph (discovery as every node on this host has it) and the
    # run goes on until both readers of the command topics have dropped its samples: a run that
    # ends before the graph has discovered a stray says nothing about the pinning (CI saw one).
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    out = tmp_path / "run"
    # with the channel's default watchdog (0.5 s): the intruder joining no longer stalls the
    # graph (auv_msgs_py/transport.py), so the run stays the offline one
    with long_sil_run(out, "--no-figures", env=env) as proc:
        _no_shared_memory(out)
        # the intruder has ROS's own setup (LOCALHOST: shared memory and UDP): found all the same
        _run_intruder_until_dropped(env, {"/actuator_channel", "/plant"})
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=180)
    assert proc.returncode == 130, err
    sil = np.load(out / "timeseries.npz")
    # by stamp: the samples of an interrupted run's last moments may be incomplete in the bag
    idx = np.round(sil["t"] * 100).astype(int)
    off = run_offline(
        configure(Scenario.load("paper"), duration=(int(idx[-1]) + 1) / 100)
    ).result.series
    assert len(idx) > 100
    for k in ("x", "y", "psi", "u", "v", "r", "mu_u", "mu_r", "tau_u", "tau_r"):
        assert np.array_equal(sil[k], off[k][idx]), k  # bit for bit, forged ones nowhere
    m = json.loads((out / "metrics.json").read_text())
    assert m["samples_recorded_complete"] == len(idx)
    # the plant's last word ("stopped", its final count) can be lost with its writer while the
    # flooded recorder lags (CI saw it); the bag then says its count is a lower bound
    if "samples_published" in m:
        assert len(idx) <= m["samples_published"]
    else:
        assert m["samples_published_at_least"] <= len(idx)
    assert m["foreign_commands"] > 0
    assert m["foreign_samples"]["/auv/control/mu"] > 0
    assert m["foreign_samples"]["/auv/actuator/tau"] > 0
    events = json.loads((out / "events.json").read_text())
    named = [e for e in events if e["kind"] == "foreign_publisher"]
    topics = {e["topic"] for e in named if e["node"] == "/intruder"}
    assert {"/auv/control/mu", "/auv/actuator/tau"} <= topics, named
    assert {e["reported_by"] for e in named} >= {"/actuator_channel", "/plant"}
    log = (out / "logs" / "actuator_channel.log").read_text()
    assert "foreign publisher on /auv/control/mu: /intruder" in log
