"""Source pinning (docs/security.md): a stray publisher on the domain floods the command topics
with forged, correctly stamped commands; the graph applies none of them and says who it was.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from auv_ftc_ros.builders.offline import configure, run_offline
from auv_ftc_ros.builders.scenario import Scenario
from conftest import fresh_domain

HERE = Path(__file__).parent


def test_a_stray_commander_changes_nothing_and_is_named(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    out = tmp_path / "run"
    stray = subprocess.Popen(
        [sys.executable, str(HERE / "stray_publisher.py")],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    try:
        time.sleep(1.0)  # on the domain before the graph: every forged sample has a target
        res = subprocess.run(
            [
                sys.executable,
                "-m",
                "auv_ftc_ros.apps.cli",
                "sil",
                "--duration",
                "6",
                "--out",
                str(out),
                "--no-figures",
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
    finally:
        stray.kill()
        stray.communicate()
    assert res.returncode == 0, res.stderr
    sil = np.load(out / "timeseries.npz")
    off = run_offline(configure(Scenario.load("paper"), duration=6.0)).result.series
    assert len(sil["t"]) == len(off["t"]) == 600
    for k in ("x", "y", "psi", "u", "v", "r", "mu_u", "mu_r", "tau_u", "tau_r"):
        assert np.max(np.abs(sil[k] - off[k])) <= 1e-9, k  # bit for bit, forged ones nowhere
    m = json.loads((out / "metrics.json").read_text())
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
