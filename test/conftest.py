"""Shared fixtures: the packaged paper scenario, a short closed-loop runner, DDS isolation.

Every test session runs DDS on its own ``ROS_DOMAIN_ID`` (other users of this host use 0), and
each multi-process test takes a fresh one from :func:`fresh_domain`, so parallel runs never
cross-talk. Discovery stays on this host.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import random
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from auv_ftc_ros.offline import OfflineRun, configure, run_offline
from auv_ftc_ros.scenario import Scenario

if "ROS_DOMAIN_ID" not in os.environ:
    os.environ["ROS_DOMAIN_ID"] = str(random.randint(100, 199))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
_SESSION_DOMAIN = int(os.environ["ROS_DOMAIN_ID"])
_next = itertools.count(1)


def wait_running(out, proc, timeout: float = 60.0) -> None:
    """Until the plant of an ``auv-ftc sil`` run writing into ``out`` has started the run."""
    import time

    deadline = time.monotonic() + timeout
    log = out / "logs" / "plant.log"
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        if log.exists() and "start:" in log.read_text():
            return
        time.sleep(0.2)
    raise AssertionError("SIL run did not start")


@contextlib.contextmanager
def long_sil_run(out: Path, *args: str, env: dict[str, str]) -> Iterator[subprocess.Popen[str]]:
    """A running ``auv-ftc sil`` writing into ``out``, longer (3000 s) than any test waits on
    any machine, yielded once its plant has started; killed on exit if the test left it running.
    """
    cmd = [sys.executable, "-m", "auv_ftc_ros.cli", "sil", "--duration", "3000", "--out", str(out)]
    proc = subprocess.Popen(
        [*cmd, *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        wait_running(out, proc)
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def fresh_domain() -> int:
    """A domain id for one multi-process test, distinct from the session's and each other's."""
    return 100 + (_SESSION_DOMAIN - 100 + next(_next)) % 130


@pytest.fixture(scope="session")
def paper() -> Scenario:
    return Scenario.load("paper")


def run_scenario(scenario: Scenario, *sets: str, **kw: object) -> OfflineRun:
    """Run ``scenario`` offline with CLI-style choices."""
    return run_offline(configure(scenario, overrides=sets, **kw))  # type: ignore[arg-type]


@pytest.fixture(scope="session")
def sil_run(tmp_path_factory):
    """One short lock-step SIL run of the paper scenario (3 s), shared by the tests that read it."""
    import subprocess
    import sys

    out = tmp_path_factory.mktemp("sil_run")
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    res = subprocess.run(
        [sys.executable, "-m", "auv_ftc_ros.cli", "sil", "--duration", "3", "--out", str(out)],
        env=env, capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    return out
