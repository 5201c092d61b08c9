"""The suite's own guards (test/conftest.py), each shown on a generated test file run by a pytest
of its own with this suite's configuration: a hung test is stopped within its limit with its
stack, also one stuck in C with the GIL held; a test or fixture that leaves a node or a context
for the garbage collector fails, named, and its process still exits.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from conftest import fresh_domain, hard_limit

ROOT = Path(__file__).resolve().parents[1]
LIMIT_S = 2.0  # the generated tests' time limit
ROOM_S = 2.0  # and their teardown room (conftest.TEARDOWN_ROOM_S): a provoked hang ends sooner
STARTUP_S = 60.0  # a pytest of its own starting on a loaded machine (imports, collection)


def _pytest(tmp_path: Path, source: str, *opts: str) -> tuple[subprocess.CompletedProcess, float]:
    """Run pytest on ``source`` (a test module) with this suite's pyproject.toml and conftest.py
    and a time limit of :data:`LIMIT_S`; the run and its wall time.
    """
    test = tmp_path / "test_generated.py"
    test.write_text(textwrap.dedent(source))
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join([str(ROOT / "test"), os.environ.get("PYTHONPATH", "")]),
        ROS_DOMAIN_ID=str(fresh_domain()),
        AUV_FTC_TEARDOWN_ROOM_S=str(ROOM_S),
    )
    cmd = [sys.executable, "-m", "pytest", "-c", str(ROOT / "pyproject.toml"), "-p", "conftest"]
    cmd += ["--rootdir", str(tmp_path), "-p", "no:cacheprovider", "-o", f"timeout={LIMIT_S}"]
    cmd += ["-q", *opts, str(test)]
    start = time.monotonic()
    res = subprocess.run(
        cmd,
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=hard_limit(LIMIT_S, ROOM_S) + 120,
    )
    return res, time.monotonic() - start


def _reports(out: str) -> str:
    """A run's output before its short summary, whose lines repeat each report (cut to the
    terminal's width, but whole where the environment says ``CI``: pytest's rule).
    """
    return out.split("short test summary info")[0]


def test_a_hung_test_fails_within_its_limit_with_its_stack_and_the_session_goes_on(tmp_path):
    res, wall = _pytest(
        tmp_path,
        """
        import threading
        import time

        def test_sleeps_for_ever():
            threading.Thread(target=time.sleep, args=(1000,), name="bystander", daemon=True).start()
            time.sleep(1000)

        def test_waits_for_a_lock_nobody_releases():
            lock = threading.Lock()
            lock.acquire()
            lock.acquire()

        def test_after_them():
            pass
        """,
    )
    out = res.stdout + res.stderr
    assert res.returncode == 1, out
    assert wall < 2 * LIMIT_S + STARTUP_S, f"{wall:.0f} s"
    assert "2 failed, 1 passed" in out, out
    assert _reports(out).count(f"Failed: Timeout (>{LIMIT_S}s) from pytest-timeout") == 2, out
    # the stack of the hung test, down to the line it hung on, and of every other thread
    assert ">       time.sleep(1000)\nE       Failed: Timeout" in out, out
    assert ">       lock.acquire()\nE       Failed: Timeout" in out, out
    assert "Stack of bystander" in out, out


def test_a_test_stuck_in_c_with_the_gil_held_is_ended_with_every_threads_stack(tmp_path):
    res, wall = _pytest(
        tmp_path,
        """
        import ctypes
        import threading
        import time

        def test_blocked_in_c():
            threading.Thread(target=time.sleep, args=(1000,), daemon=True).start()
            libc = ctypes.PyDLL(None)  # a PyDLL call keeps the GIL
            mutex = ctypes.create_string_buffer(64)  # zeroed: an unlocked glibc mutex
            libc.pthread_mutex_lock(mutex)
            libc.pthread_mutex_lock(mutex)  # its owner locks it again: for ever
        """,
    )
    out = res.stdout + res.stderr
    assert res.returncode == 1, out
    assert hard_limit(LIMIT_S, ROOM_S) < wall < hard_limit(LIMIT_S, ROOM_S) + STARTUP_S, (
        f"{wall:.0f} s"
    )
    assert f"Timeout (0:00:{hard_limit(LIMIT_S, ROOM_S):02.0f})!" in res.stderr, (
        res.stderr
    )  # faulthandler
    assert "in test_blocked_in_c" in res.stderr, res.stderr
    assert res.stderr.count("Thread 0x") >= 2, res.stderr  # every thread: the sleeper too


def test_a_node_or_context_left_for_the_collector_fails_the_test_that_left_it(tmp_path):
    res, wall = _pytest(
        tmp_path,
        """
        import pytest
        import rclpy
        from rclpy.node import Node

        def test_leaves_a_node_and_its_context():
            ctx = rclpy.Context()
            rclpy.init(context=ctx)
            rclpy.create_node("forgotten", context=ctx)

        class HalfBuilt(Node):
            def __init__(self, **kwargs):
                super().__init__("half_built", **kwargs)
                raise ValueError("a bad parameter")

        def test_a_node_whose_init_raises(context):
            with pytest.raises(ValueError):
                HalfBuilt(context=context)

        def test_cleans_up(ros):
            ros.node(rclpy.create_node, "tidy")

        @pytest.fixture(scope="module")
        def held():
            ctx = rclpy.Context()
            rclpy.init(context=ctx)
            yield rclpy.create_node("held", context=ctx)  # destroyed by nobody

        def test_uses_it_first(held):
            pass

        def test_uses_it_last(held):
            pass
        """,
        "-rE",
    )
    out = res.stdout + res.stderr
    assert res.returncode == 1, out
    assert wall < STARTUP_S + 30, f"{wall:.0f} s"  # its process exits: nothing left to hang
    assert "5 passed" in out and "3 errors" in out, out
    name = "test_generated.py::"
    report = f"{name}test_leaves_a_node_and_its_context left ROS objects for the garbage collector"
    assert report in out, out
    assert f"node 'forgotten' (Node), made by test {name}test_leaves_a_node" in out, out
    # the forgotten node's and the held one's
    assert _reports(out).count("context of domain") == 2, out
    assert f"node 'half_built' (HalfBuilt), made by test {name}test_a_node_whose_init" in out, out
    # a module's fixture: not while it is in use, at the end of its scope
    assert f"ERROR {name}test_uses_it_last" in out and f"ERROR {name}test_uses_it_first" not in out
    held = f"node 'held' (Node), made by fixture 'held' (module scope) set up for {name}"
    assert held + "test_uses_it_first" in out, out
    assert "tidy" not in out, out
