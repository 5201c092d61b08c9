"""The lock-step graph on a loaded host: with every core busy, discovery is slow (a publisher's
endpoint is known before its node's name), and the graph must still be right, run after run.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
from collections.abc import Iterator

import numpy as np
import pytest

from auv_ftc_ros.builders.offline import configure, run_offline
from auv_ftc_ros.builders.scenario import Scenario
from conftest import fresh_domain

RUNS = 2  # two graphs in a row under the same load (three cost the suite 8-10 s more)
DURATION_S = 1.0


@contextlib.contextmanager
def busy_cores(n: int = os.cpu_count() or 2) -> Iterator[None]:
    """``n`` busy-looping processes for the duration of the block."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        yield
    finally:
        for h in hogs:
            h.kill()
            h.wait()


# two graphs beside busy loops: 108 s seen on a loaded machine (docs/running.md, "Time limits")
@pytest.mark.timeout(600)
def test_the_graph_is_right_with_every_core_busy(tmp_path):
    off = run_offline(configure(Scenario.load("paper"), duration=DURATION_S)).result.series
    with busy_cores():
        for k in range(RUNS):
            out = tmp_path / f"run{k}"
            env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
            res = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "auv_ftc_ros.apps.cli",
                    "sil",
                    "--duration",
                    str(DURATION_S),
                    "--out",
                    str(out),
                    "--no-figures",
                ],
                env=env,
                capture_output=True,
                text=True,
                timeout=600,
            )
            assert res.returncode == 0, f"run {k}: {res.stderr}"
            m = json.loads((out / "metrics.json").read_text())
            assert m["foreign_commands"] == 0 and m["foreign_samples"] == {}, m
            assert m["failsafe_without_command"] == 0
            sil = np.load(out / "timeseries.npz")
            assert len(sil["t"]) == len(off["t"])
            for key in off:
                assert np.array_equal(sil[key], off[key]), f"run {k}: {key}"
