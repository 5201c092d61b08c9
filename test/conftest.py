"""Shared fixtures: the packaged paper scenario, a short closed-loop runner, DDS isolation; the
suite's two guards.

Every test session runs DDS on its own ``ROS_DOMAIN_ID`` (other users of this host use 0), and
each multi-process test takes a fresh one from :func:`fresh_domain`, so parallel runs never
cross-talk. Discovery stays on this host.

The guards (test/test_harness.py shows both at work):

- no ROS object for the garbage collector: a collector that finalizes an rclpy node can hang the
  process in Fast DDS (``auv_msgs_py.lifecycle``), so every node and initialized context this
  process makes is held here until it is destroyed, and one left undestroyed when the test or
  fixture that made it ends fails that test, named, and is destroyed then (:func:`ros_scope`
  makes and destroys them for a test);
- a hang fails fast and says where: pytest-timeout (pyproject.toml: ``timeout``, signal method)
  fails a test past its limit with the stacks of every thread; a test stuck in C with the GIL
  held, which no Python signal handler can interrupt, is stopped by faulthandler's C watchdog
  (:func:`hard_limit`), which dumps every thread's stack and ends the process; so are a hung
  collection and a hung exit.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import faulthandler
import functools
import itertools
import os
import random
import shutil
import subprocess
import sys
import textwrap
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar

import pytest
import pytest_timeout
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from auv_ftc_ros.builders.offline import OfflineRun, configure, run_offline
from auv_ftc_ros.builders.scenario import Scenario
from auv_msgs_py import lifecycle
from auv_msgs_py.node_tools import init_context

if "ROS_DOMAIN_ID" not in os.environ:
    os.environ["ROS_DOMAIN_ID"] = str(random.randint(100, 199))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
_SESSION_DOMAIN = int(os.environ["ROS_DOMAIN_ID"])
# the containers' tests need an image: `make docker-test` builds one and names it (docker/test.sh)
collect_ignore = [] if os.environ.get("AUV_FTC_DOCKER_IMAGE") else ["docker"]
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
    cmd = [
        sys.executable,
        "-m",
        "auv_ftc_ros.apps.cli",
        "sil",
        "--duration",
        "3000",
        "--out",
        str(out),
    ]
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


NodeT = TypeVar("NodeT", bound=Node)


class RosScope:
    """An initialized rclpy Context of this process and the nodes and executors a test makes in
    it, every one destroyed when the scope ends (:func:`ros_scope`), whatever the test did.
    """

    def __init__(self, context: Context) -> None:
        self.context = context
        self._executors: list[SingleThreadedExecutor] = []
        self._nodes: list[Node] = []

    def node(self, make: Callable[..., NodeT] = rclpy.create_node, *args: Any, **kw: Any) -> NodeT:
        """``make(*args, context=<this context>, **kw)``: a node class or ``rclpy.create_node``
        (the default, with the node's name as ``args``); destroyed at the scope's end.
        """
        node = make(*args, context=self.context, **kw)
        self._nodes.append(node)
        return node

    def executor(self) -> SingleThreadedExecutor:
        """A single-threaded executor on this context, shut down at the scope's end (before the
        nodes are destroyed).
        """
        executor = SingleThreadedExecutor(context=self.context)
        self._executors.append(executor)
        return executor

    def close(self) -> None:
        """Shut down the executors, destroy the nodes (the last made first), shut down and
        destroy the context.
        """
        try:
            while self._executors:
                self._executors.pop().shutdown()
            while self._nodes:
                lifecycle.destroy(self._nodes.pop())
        finally:
            rclpy.try_shutdown(context=self.context)
            self.context.destroy()


@contextlib.contextmanager
def ros_scope(domain_id: int | None = None) -> Iterator[RosScope]:
    """A :class:`RosScope` on ``domain_id`` (the session's when None), discovery on this host."""
    ctx = Context()
    init_context(ctx, domain_id)
    scope = RosScope(ctx)
    try:
        yield scope
    finally:
        scope.close()


@pytest.fixture
def ros() -> Iterator[RosScope]:
    """A :class:`RosScope` on the session's domain for one test."""
    with ros_scope() as scope:
        yield scope


@pytest.fixture
def context(ros: RosScope) -> Context:
    """An initialized Context for one test, shut down after it (the test destroys its nodes)."""
    return ros.context


class DomainNode:
    """A node of the test process on a graph's domain (:func:`on_domain`), with its executor."""

    def __init__(self, node: Any, executor: Any) -> None:
        self.node, self.executor = node, executor

    def spin_until(self, done: Callable[[], bool], timeout: float, why: Callable[[], str]) -> None:
        """Process callbacks until ``done()``; fails with ``why()`` after ``timeout`` s."""
        import time

        deadline = time.monotonic() + timeout
        while not done():
            assert time.monotonic() < deadline, why()
            self.executor.spin_once(timeout_sec=0.1)


@contextlib.contextmanager
def on_domain(env: dict[str, str], name: str) -> Iterator[DomainNode]:
    """A node ``name`` on ``env``'s domain (discovery as the tests': this host), destroyed with
    its executor and context on exit: what the tests use to watch a graph from outside.
    """
    with ros_scope(int(env["ROS_DOMAIN_ID"])) as ros:
        node = ros.node(rclpy.create_node, name)
        executor = ros.executor()
        executor.add_node(node)
        yield DomainNode(node, executor)


def wait_simulated(env: dict[str, str], seconds: float, timeout: float = 300.0) -> float:
    """Until the graph on ``env``'s domain has advanced ``seconds`` of simulated time (read from
    ``/clock``, whatever the machine's speed); the simulated time reached.
    """
    from auv_msgs_py import contract as c
    from auv_msgs_py.cdr import unpack_clock
    from auv_msgs_py.node_tools import subscription

    stamps: list[float] = []
    with on_domain(env, "sim_time_waiter") as watcher:
        subscription(watcher.node, c.CLOCK, lambda data: stamps.append(unpack_clock(data) / 1e9))
        watcher.spin_until(
            lambda: bool(stamps) and stamps[-1] - stamps[0] >= seconds,
            timeout,
            lambda: f"simulated time stalled at {stamps[-1:]}",
        )
    return stamps[-1]


def param_set(env: dict[str, str], node: str, name: str, value: str) -> None:
    """``auv-ftc param set NODE NAME VALUE`` on ``env``'s graph, as a user types it; it must
    say it set the parameter.
    """
    res = subprocess.run(
        [sys.executable, "-m", "auv_ftc_ros.apps.cli", "param", "set", node, name, value,
         "--timeout", "30"],
        env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert res.returncode == 0 and "Set parameter successful" in res.stdout, res.stderr


def wait_recorded_past(
    env: dict[str, str],
    first: Callable[[dict[str, float]], bool],
    topic_name: str = "auv/fault_truth",
    extra: int = 50,
    timeout: float = 300.0,
) -> None:
    """Until the recorder of the graph on ``env``'s domain has recorded ``extra`` samples of a
    labelled per-sample topic past the first the graph published with ``first(values)`` (the
    recorder may lag the lock-step graph by seconds under load, and a run stopped with Ctrl-C
    before it caught up has a bag without them: a wait on simulated time alone is a race).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from auv_msgs_py import contract as c
    from auv_msgs_py.convert import labelled_values
    from auv_msgs_py.node_tools import subscription

    seen: dict[str, int] = {"first": -1, "recorded": 0}
    topic = next(t for t in c.PER_SAMPLE if t.name == topic_name)
    truth = c.resolve(topic.name)

    def on_truth(data: bytes) -> None:
        values = labelled_values(deserialize_message(data, Float64MultiArray))
        if seen["first"] < 0 and first(values):
            seen["first"] = round(values["stamp_s"] / 0.01)

    def on_diag(data: bytes) -> None:
        for st in deserialize_message(data, DiagnosticArray).status:
            counts = {kv.key: kv.value for kv in st.values}
            if st.name.endswith(c.RECORDER) and counts.get(truth, "").isdigit():
                seen["recorded"] = int(counts[truth])

    with on_domain(env, "record_waiter") as watcher:
        subscription(watcher.node, topic, on_truth)
        subscription(watcher.node, c.DIAGNOSTICS, on_diag)
        watcher.spin_until(
            lambda: seen["first"] >= 0 and seen["recorded"] > seen["first"] + extra,
            timeout,
            lambda: f"the recorder did not record the samples: {seen}",
        )


def graph_node_names(
    env: dict[str, str], expect: Sequence[str], timeout: float = 60.0
) -> list[str]:
    """The node names of the graph on ``env``'s domain, as ``ros2 node list`` would list them
    (one entry per node, duplicates kept), once every name of ``expect`` is there and the list
    has not changed for a second.
    """
    import time

    with on_domain(env, "node_lister") as lister:
        deadline = time.monotonic() + timeout
        names: list[str] = []
        stable_since = time.monotonic()
        while time.monotonic() - stable_since < 1.0:
            assert time.monotonic() < deadline, f"the node list never settled: {names}"
            now = [n for n, _ in lister.node.get_node_names_and_namespaces() if n != "node_lister"]
            if sorted(now) != sorted(names) or not set(expect) <= set(now):
                names, stable_since = now, time.monotonic()
            time.sleep(0.1)
    return names


def fresh_domain() -> int:
    """A domain id for one multi-process test, distinct from the session's and each other's."""
    return 100 + (_SESSION_DOMAIN - 100 + next(_next)) % 130


def vehicle_cli(command: str, vehicle: Path, out: Path) -> subprocess.CompletedProcess[str]:
    """``auv-ftc COMMAND --vehicle VEHICLE --out OUT --duration 1`` (``sim`` or ``sil``, on a
    fresh domain), run to its end: what the tests of a refused vehicle file run.
    """
    return subprocess.run(
        [sys.executable, "-m", "auv_ftc_ros.apps.cli", command, "--vehicle", str(vehicle),
         "--out", str(out), "--duration", "1"],
        capture_output=True, text=True, timeout=120,
        env=dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain())),
    )  # fmt: skip


@pytest.fixture(scope="session")
def paper() -> Scenario:
    return Scenario.load("paper")


def run_scenario(scenario: Scenario, *sets: str, **kw: object) -> OfflineRun:
    """Run ``scenario`` offline with CLI-style choices."""
    return run_offline(configure(scenario, overrides=sets, **kw))  # type: ignore[arg-type]


@dataclasses.dataclass
class SharedRun:
    """The shared SIL run: its directory, and what went wrong ('' when nothing did)."""

    out: Path
    problem: str


def run_problem(res: subprocess.CompletedProcess[str], out: Path) -> str:
    """'' for a run that exited 0 with its record, else the launcher's message and the tail of
    every node log, so the one failing test says why.
    """
    missing = [f for f in ("metrics.json", "timeseries.npz") if not (out / f).exists()]
    if res.returncode == 0 and not missing:
        return ""
    lines = [f"auv-ftc sil exited {res.returncode}; missing {missing}", res.stderr.strip()]
    for log in sorted((out / "logs").glob("*.log")):
        tail = log.read_text(errors="replace").splitlines()[-8:]
        lines += [f"--- {log.name} (last {len(tail)} lines)", *tail]
    return "\n".join(lines)


@pytest.fixture(scope="session")
def shared_sil_run(tmp_path_factory) -> SharedRun:
    """One short lock-step SIL run of the paper scenario (3 s), shared by the tests that read it."""
    out = tmp_path_factory.mktemp("sil_run")
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    res = subprocess.run(
        [sys.executable, "-m", "auv_ftc_ros.apps.cli", "sil", "--duration", "3", "--out", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    return SharedRun(out, run_problem(res, out))


@pytest.fixture
def sil_run(shared_sil_run: SharedRun) -> Path:
    """The shared run's directory; a test that reads it is skipped, naming the failure, when the
    run went wrong (``test_sil.py::test_the_shared_sil_run_is_complete`` fails then, with why).
    """
    if shared_sil_run.problem:
        pytest.skip(
            "the shared SIL run failed (test_the_shared_sil_run_is_complete says why): "
            + shared_sil_run.problem.splitlines()[0]
        )
    return shared_sil_run.out


def installed_dist(
    where: Path, name: str, module: str, source: str, group: str = "auv_ftc.controllers"
) -> None:
    """A minimal installed distribution in ``where``: ``module.py`` and a dist-info whose entry
    point ``name`` under ``group`` is ``module:PLUGIN`` (as pip would leave it).
    """
    (where / f"{module}.py").write_text(textwrap.dedent(source))
    info = where / f"{module}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {module}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{group}]\n{name} = {module}:PLUGIN\n")


EXAMPLE_PLUGIN = Path(__file__).resolve().parents[1] / "examples" / "auv_ftc_example_controller"


@pytest.fixture(scope="session")
def plugin_env(tmp_path_factory) -> dict[str, str]:
    """The environment of a user who ``pip install``-ed the example plug-in (into a target
    directory on ``PYTHONPATH``, so the project's own venv is left as it is), plus a plug-in
    that fails to import, one whose law branches on a value (the scalar engine only), one
    whose law diverges when it starts more than 20 m from the reference and one that raises.
    """
    target = tmp_path_factory.mktemp("site")
    source = tmp_path_factory.mktemp("build") / EXAMPLE_PLUGIN.name  # setuptools builds in the tree
    shutil.copytree(EXAMPLE_PLUGIN, source, ignore=shutil.ignore_patterns("build", "*.egg-info"))
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--target",
            str(target),
            str(source),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    installed_dist(
        target, "broken_law", "broken_law", "raise ImportError('no module named scipy_fancy')\n"
    )
    laws = {
        # a branch on a value: the batch engine cannot run it
        "branching_law": "push = self.gains.push if state.x < ref.pos[0] else -self.gains.push",
        # non-finite at once when it starts more than 20 m from the reference
        "diverging_law": """
            far = self.ops.hypot(state.x - ref.pos[0], state.y - ref.pos[1]) > 20.0
            push = self.ops.where(far & (t < 1.0), float("nan"), self.gains.push)""",
        # a bug of the law's own, one second in
        "raising_law": """
            if t > 1.0:
                raise ZeroDivisionError("the law's own bug")
            push = self.gains.push""",
    }
    for name, compute in laws.items():
        installed_dist(target, name, name, _law_module(name, compute))
    path = os.pathsep.join(p for p in (str(target), os.environ.get("PYTHONPATH", "")) if p)
    return dict(os.environ, PYTHONPATH=path, ROS_DOMAIN_ID=str(fresh_domain()))


def _law_module(name: str, compute: str) -> str:
    """A plug-in module: one gain ``push`` (N), a stateless law whose ``compute`` is the given
    lines ending with ``push`` set, commanding ``(push, 0)``.
    """
    body = textwrap.indent(textwrap.dedent(compute).strip("\n"), " " * 8)
    return (
        textwrap.dedent(
            """
            from dataclasses import dataclass
            from auv_ftc_ros.api import ControlOutput, ControllerPlugin, gain

            @dataclass(frozen=True)
            class Gains:
                push: float = gain(100.0, "surge force", unit="N", lo=0.0)

            class Law:
                def __init__(self, gains, context, ops):
                    self.gains, self.ops = gains, ops

                def reset(self):
                    pass

                def retune(self, gains):
                    self.gains = gains

                def compute(self, t, state, ref):
            """
        )
        + body
        + f"""
        return ControlOutput((push, 0.0 * push), {{}})


PLUGIN = ControllerPlugin("{name}", Gains, Law)
"""
    )


# --- guard 1: no ROS object for the garbage collector ---------------------------------------


@dataclasses.dataclass
class _Made:
    """A node or an initialized context this process made, held (so that the collector never
    finalizes it) until it is found destroyed, and who made it.
    """

    obj: Any
    what: str
    maker: str  # "fixture 'f' (module scope) set up for t", "test t" or "no test"
    fixture: Any  # the FixtureDef of the fixture that made it, None for a test or no test
    instance: int  # how many instances of that fixture had finished when it was made
    item: str | None  # the test in whose setup, call or teardown it was made


_MADE: list[_Made] = []
# who is making things now, innermost last: (maker, fixture, test)
_MAKERS: list[tuple[str, Any, str | None]] = []
_FINISHED: collections.Counter[Any] = collections.Counter()  # FixtureDef -> instances torn down


def _made(obj: Any, what: str) -> None:
    maker, fixture, item = _MAKERS[-1] if _MAKERS else ("no test", None, None)
    _MADE.append(_Made(obj, what, maker, fixture, _FINISHED[fixture], item))


def _alive(made: _Made) -> bool:
    """Whether ``made`` still holds an rcl object its finalizer would destroy."""
    try:
        if isinstance(made.obj, Context):
            return made.obj.ok()
        with made.obj.handle:
            return True
    except AttributeError:  # rclpy's Node.__init__ raised before it made the rcl node
        return False
    except Exception:  # InvalidHandle: destroyed (or its destruction requested)
        return False


def _track_ros_objects() -> None:
    """Register every node at its ``__init__`` (before it can raise) and every context once
    initialized.
    """
    node_init, context_init = Node.__init__, Context.init

    @functools.wraps(node_init)
    def init_node(self: Node, node_name: str, *args: Any, **kwargs: Any) -> None:
        _made(self, f"node {node_name!r} ({type(self).__name__})")
        node_init(self, node_name, *args, **kwargs)

    @functools.wraps(context_init)
    def init_context_(self: Context, *args: Any, **kwargs: Any) -> None:
        context_init(self, *args, **kwargs)
        _made(self, f"context of domain {self.get_domain_id()}")

    Node.__init__ = init_node  # type: ignore[method-assign]
    Context.init = init_context_  # type: ignore[method-assign]


_track_ros_objects()


def undestroyed() -> list[str]:
    """What is alive of what this process made (nodes, initialized contexts), described."""
    return [m.what for m in _MADE if _alive(m)]


def _take_leaks(due: Callable[[_Made], bool]) -> list[_Made]:
    """Forget what is destroyed; destroy and return what is alive and ``due`` (its maker has
    ended): nodes first, then contexts, by code, never by the collector.
    """
    _MADE[:] = [m for m in _MADE if _alive(m)]
    leaks = sorted((m for m in _MADE if due(m)), key=lambda m: isinstance(m.obj, Context))
    _MADE[:] = [m for m in _MADE if not due(m)]
    for m in leaks:
        if isinstance(m.obj, Context):
            rclpy.try_shutdown(context=m.obj)
        else:
            lifecycle.destroy(m.obj)
    return leaks


def _leak_report(where: str, leaks: list[_Made]) -> str:
    lines = [f"{where} left ROS objects for the garbage collector (destroyed now):"]
    lines += [f"  {m.what}, made by {m.maker}" for m in leaks]
    lines.append(
        "a node the collector finalizes can hang the process in Fast DDS: destroy every node "
        "(destroy_node) and shut down every context you init (try_shutdown), in a finally or "
        "a fixture's teardown (test/conftest.py: ros_scope, the ros fixture)"
    )
    return "\n".join(lines)


@pytest.hookimpl(wrapper=True)
def pytest_fixture_setup(fixturedef: Any, request: Any) -> Any:
    test = _MAKERS[-1][2] if _MAKERS else None
    maker = f"fixture {fixturedef.argname!r} ({fixturedef.scope} scope) set up for {test}"
    _MAKERS.append((maker, fixturedef, test))
    try:
        return (yield)
    finally:
        _MAKERS.pop()


def pytest_fixture_post_finalizer(fixturedef: Any, request: Any) -> None:
    # once per instance, after the fixture's own teardown: what the instance made is due
    _FINISHED[fixturedef] += 1


def _leaks_of(item: pytest.Item) -> str:
    """The report of what ``item`` (its body, its teardown) or a fixture instance finished by
    now left alive, destroyed now; '' when nothing.
    """
    leaks = _take_leaks(
        lambda m: (
            (m.fixture is None and m.item == item.nodeid)
            or (m.fixture is not None and _FINISHED[m.fixture] > m.instance)
        )
    )
    return _leak_report(item.nodeid, leaks) if leaks else ""


@pytest.hookimpl(wrapper=True)
def pytest_runtest_teardown(item: pytest.Item, nextitem: pytest.Item | None) -> Any:
    # checked after every fixture this teardown finished (a module's or the session's after
    # their last test), so that what a wider fixture holds is not counted before its end
    try:
        result = yield
    except BaseException as exc:
        report = _leaks_of(item)
        if report:
            exc.add_note(report)
        raise
    report = _leaks_of(item)
    if report:
        pytest.fail(report, pytrace=False)
    return result


# --- guard 2: a hang fails fast and says where ----------------------------------------------

COLLECT_LIMIT_S = 300.0  # s for conftest, collection and session start, a hung import stopped
EXIT_LIMIT_S = 120.0  # s from the session's end to the process's exit (the last finalizers)
_STDERR: list[int] = []  # a copy of the terminal's stderr: pytest captures fd 2 during tests


# s of room for the teardown a timed-out test still runs; the meta-tests' own sessions
# (test_harness.py) take less, so that a hang they provoke is over sooner
TEARDOWN_ROOM_S = float(os.environ.get("AUV_FTC_TEARDOWN_ROOM_S", "10"))


def hard_limit(timeout: float, room: float = TEARDOWN_ROOM_S) -> float:
    """The seconds after which faulthandler ends the process of a test whose pytest-timeout
    limit is ``timeout`` and which is still running: the signal had no Python frame to run in
    (stuck in C with the GIL held, or a teardown that hangs after it); twice the limit and
    ``room`` (:data:`TEARDOWN_ROOM_S`).
    """
    return 2.0 * timeout + room


def _watchdog(seconds: float) -> None:
    """Dump every thread's stack and end the process in ``seconds`` unless re-armed first (a C
    thread: it runs while the main thread holds the GIL); off for 0.
    """
    if seconds > 0 and _STDERR:
        faulthandler.dump_traceback_later(seconds, exit=True, file=_STDERR[0])
    else:
        faulthandler.cancel_dump_traceback_later()


def pytest_configure(config: pytest.Config) -> None:
    # pytest's capture is suspended here: fd 2 is the terminal's (or the caller's pipe)
    _STDERR[:] = [os.dup(2)]
    _watchdog(COLLECT_LIMIT_S)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Any:
    _MAKERS.append((f"test {item.nodeid}", None, item.nodeid))
    try:
        timeout = pytest_timeout._get_item_settings(item).timeout or 0.0
    except AttributeError:  # pytest-timeout disabled (-p no:timeout): no limit
        timeout = 0.0
    _watchdog(hard_limit(timeout) if timeout > 0 else 0.0)
    try:
        return (yield)
    finally:
        _MAKERS.pop()
        _watchdog(COLLECT_LIMIT_S)  # until the next test re-arms it


@pytest.hookimpl(trylast=True)
def pytest_sessionfinish(session: pytest.Session) -> None:
    leaks = _take_leaks(lambda m: True)
    if leaks:  # made outside any test (collection): no test to fail, the session fails
        report = _leak_report("the session (outside any test)", leaks)
        os.write(_STDERR[0] if _STDERR else 2, f"\n{report}\n".encode())
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
    _watchdog(EXIT_LIMIT_S)  # never cancelled: the process exits before, or is ended
