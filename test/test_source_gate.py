"""The race of a publisher discovered before its node's name (docs/security.md): samples of a
friend whose name the graph does not know yet are held and delivered, never taken for a
stranger's; a stranger is still dropped and named; nothing unverified is ever delivered.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from types import SimpleNamespace

import pytest
import rclpy

from auv_msgs_py import contract as c
from auv_msgs_py.cdr import pack_wrench, unpack_wrench
from auv_msgs_py.node_tools import (
    SourceGuard,
    diagnostics_publisher,
    publisher,
    subscription,
)
from auv_msgs_py.source_gate import (
    UNKNOWN_NODE_NAME,
    UNKNOWN_NODE_NAMESPACE,
    Endpoint,
    SourceGate,
)
from conftest import fresh_domain, on_domain, ros_scope

FRIEND, STRANGER = b"f" * 16, b"s" * 16


class Graph:
    """A graph lookup that answers 'unknown name' for the first ``unnamed_for`` lookups."""

    def __init__(self, unnamed_for: int, name: str = "controller", present_after: int = 0):
        self.calls = 0
        self.unnamed_for, self.name, self.present_after = unnamed_for, name, present_after

    def __call__(self) -> list[Endpoint]:
        self.calls += 1
        if self.calls <= self.present_after:
            return []  # not even the endpoint is known yet
        if self.calls <= self.unnamed_for:
            return [Endpoint(FRIEND, UNKNOWN_NODE_NAMESPACE, UNKNOWN_NODE_NAME)]
        return [Endpoint(FRIEND, "/", self.name), Endpoint(STRANGER, "/", "intruder")]


def gate_for(graph: Graph, clock: list[float] | None = None, timeout: float = 5.0):
    got, dropped = [], []
    t = clock if clock is not None else [0.0]
    gate = SourceGate(
        graph,
        "/",
        ["controller"],
        got.append,
        lambda data, gid, node: dropped.append((data, node)),
        timeout,
        clock=lambda: t[0],
    )
    return gate, got, dropped, t


@pytest.mark.parametrize("present_after", [0, 2])
def test_a_friend_named_late_is_held_then_delivered_in_order(present_after):
    graph = Graph(unnamed_for=4, present_after=present_after)
    gate, got, dropped, t = gate_for(graph)
    for k in range(3):
        gate.offer(b"%d" % k, FRIEND)
        t[0] += 0.01
    assert got == [] and dropped == [] and gate.holding  # nothing unverified delivered
    while gate.holding:
        gate.poll()
        t[0] += 0.05
    gate.offer(b"3", FRIEND)  # the verdict is cached now: straight through
    assert got == [b"0", b"1", b"2", b"3"] and dropped == []
    assert gate.stats.held == 3 and gate.stats.delivered == 4
    assert gate.stats.longest_hold_s > 0.0


def test_a_late_name_of_another_node_is_dropped_and_named():
    gate, got, dropped, t = gate_for(Graph(unnamed_for=2, name="impostor"))
    gate.offer(b"0", FRIEND)
    for _ in range(3):
        gate.poll()
        t[0] += 0.05
    assert got == [] and dropped == [(b"0", "/impostor")]


def test_a_stranger_is_dropped_at_once_and_a_never_named_one_after_the_timeout():
    gate, got, dropped, t = gate_for(Graph(unnamed_for=0), timeout=2.0)
    gate.offer(b"x", STRANGER)
    assert dropped == [(b"x", "/intruder")]
    never = Graph(unnamed_for=10**9)
    gate, got, dropped, t = gate_for(never, timeout=2.0)
    gate.offer(b"y", FRIEND)
    gate.poll()
    assert dropped == [] and gate.holding
    t[0] = 2.5
    gate.poll()
    assert got == [] and dropped == [(b"y", "unresolved (node name unknown after 2 s)")]


def test_readiness_waits_for_names_but_not_for_a_writer_that_never_names_itself():
    gate, *_, t = gate_for(Graph(unnamed_for=2))
    assert gate.waiting_for() == "the node name of 1 publisher(s)"
    assert gate.waiting_for() == "the node name of 1 publisher(s)"
    assert gate.waiting_for() == ""  # named now; the verdicts are cached for the first sample
    gate, *_, t = gate_for(Graph(unnamed_for=10**9), timeout=1.0)
    assert gate.waiting_for() != ""
    t[0] = 1.5
    assert gate.waiting_for() == ""


def _info(gid: bytes, namespace: str, name: str) -> SimpleNamespace:
    return SimpleNamespace(endpoint_gid=list(gid), node_namespace=namespace, node_name=name)


@pytest.mark.parametrize(("answer", "delivered"), [("plant_late", True), ("impostor", False)])
def test_a_pinned_subscription_over_dds_survives_the_race(answer, delivered):
    """Real DDS in one process: the subscriber's graph lookup answers 'unknown name' for its first
    lookups, then the publisher's real name (all 20 samples delivered, in order, none dropped)
    or another node's (all dropped, the publisher reported once).
    """
    with ros_scope(fresh_domain()) as ros:
        pub_node = ros.node(rclpy.create_node, "actuator_channel")
        sub_node = ros.node(rclpy.create_node, "plant")
        real = sub_node.get_publishers_info_by_topic
        lookups = [0]
        publishing = [False]

        def racing(topic: str) -> list:
            infos = real(topic)
            lookups[0] += publishing[0]
            if lookups[0] <= 3:  # unnamed until the samples flow, and for 3 lookups after
                return [
                    _info(bytes(i.endpoint_gid), UNKNOWN_NODE_NAMESPACE, UNKNOWN_NODE_NAME)
                    for i in infos
                ]
            if answer == "impostor":
                return [_info(bytes(i.endpoint_gid), "/", "impostor") for i in infos]
            return real(topic)

        sub_node.get_publishers_info_by_topic = racing  # type: ignore[method-assign]
        got: list[int] = []
        guard = SourceGuard(sub_node, diagnostics_publisher(sub_node))
        reported = []
        guard._report = reported.append  # type: ignore[method-assign]
        guard.subscribe(c.TAU, lambda data: got.append(unpack_wrench(data)[0]))
        pub = publisher(pub_node, c.TAU)
        ex = ros.executor()
        ex.add_node(pub_node)
        ex.add_node(sub_node)
        deadline = time.monotonic() + 20.0
        while pub.get_subscription_count() < 2 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)  # both readers (doorbell and GID reader) matched
        publishing[0] = True
        for k in range(20):
            pub.publish(pack_wrench(k, (float(k), 0.0), b"base_link"))
        while time.monotonic() < deadline and len(got) + guard.dropped < 20:
            ex.spin_once(timeout_sec=0.05)
        if delivered:
            assert got == list(range(20)) and guard.dropped == 0
            assert guard.stats()["held_samples"] > 0  # the race did happen
        else:
            assert got == [] and guard.dropped == 20
            assert [p.node for p in reported] == ["/impostor"]
        guard.close()


def test_a_writer_is_ready_only_once_each_listed_reader_has_matched_it():
    """Real DDS in one process: a node's guard says ``resolving sources`` while its writer has
    no reader of the topic's contract subscriber, ``sources resolved`` with the readers it
    matched once that reader is there, and again, naming it, when the recorder's joins; after
    :meth:`SourceGuard.run_started` it stops announcing.
    """
    with ros_scope(fresh_domain()) as ros:
        ex = ros.executor()
        node = ros.node(rclpy.create_node, "reference")
        pub = publisher(node, c.REFERENCE)
        announced: list[tuple[str, dict[str, str]]] = []
        guard = SourceGuard(node, diagnostics_publisher(node), writers=[(pub, c.REFERENCE)])
        guard.diag = SimpleNamespace(  # what it would publish, as (message, values)
            publish=lambda arr: announced.append(
                (arr.status[0].message, {kv.key: kv.value for kv in arr.status[0].values})
            )
        )
        ex.add_node(node)
        readers_key = c.READERS + c.REFERENCE.name

        def spin_until(done, timeout: float = 20.0) -> None:
            deadline = time.monotonic() + timeout
            while not done() and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.05)

        spin_until(lambda: len(announced) >= 1)
        assert announced[-1] == (
            c.RESOLVING_SOURCES,
            {c.REFERENCE.name: f"/{c.REFERENCE.name}: no reader of controller"},
        )
        assert not guard.resolved
        for name in ("controller", "recorder"):
            reader = ros.node(rclpy.create_node, name)
            subscription(reader, c.REFERENCE, lambda _data: None)
            ex.add_node(reader)
        ready = lambda: announced[-1][1].get(readers_key) == "controller recorder"  # noqa: E731
        spin_until(ready)
        assert ready() and guard.resolved
        assert pub.get_subscription_count() == 2  # both matched: the announcement was true
        guard.run_started()
        n = len(announced)
        spin_until(lambda: False, timeout=1.5)  # past the 1 s repeat
        assert len(announced) <= n + 1  # at most its statistics, once
        assert all(readers_key not in v for _, v in announced[n:])


def test_the_launcher_starts_no_run_before_each_writer_has_matched_the_recorder():
    """The reference node in its own process, the launcher's supervisor in this one: with only
    the controller's reader, the launcher's wait ends with the writer that has not matched the
    recorder; once a reader named ``recorder`` is there (and its readiness said), it ends at once.
    """
    from auv_ftc_ros.apps.launcher.codes import LaunchError
    from auv_ftc_ros.apps.launcher.supervision import Recording, Supervisor

    domain = fresh_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen(
        [sys.executable, "-m", "auv_ftc_ros.nodes.reference"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    rec = Recording()
    sup = Supervisor(rec, domain)
    stop = {"signal": None}
    try:
        with on_domain(env, "controller") as controller:
            subscription(controller.node, c.REFERENCE, lambda _data: None)
            sup.executor.add_node(controller.node)  # spun with the supervisor's waits
            deadline = time.monotonic() + 60.0  # the node process up, its writer matched
            while "/reference" not in rec.readers and time.monotonic() < deadline:
                sup.spin(0.1)
            with pytest.raises(LaunchError) as refused:
                sup.wait_for_nodes(1.0, ["reference"], stop)
            assert "the recorder did not match every topic" in str(refused.value)
            assert "/reference's writers of auv/reference have not matched the recorder" in str(
                refused.value
            )
            assert rec.readers["/reference"]["auv/reference"] == {"controller"}
            with on_domain(env, "recorder") as recorder:
                subscription(recorder.node, c.REFERENCE, lambda _data: None)
                subscription(recorder.node, c.DIAGNOSTICS, lambda _data: None)
                sup.executor.add_node(recorder.node)
                rec.recorder_ready = True  # what the recorder's own "ready" says
                sup.wait_for_nodes(30.0, ["reference"], stop)
                assert rec.readers["/reference"]["auv/reference"] == {"controller", "recorder"}
                sup.executor.remove_node(recorder.node)
            sup.executor.remove_node(controller.node)
    finally:
        sup.close()
        proc.terminate()
        _, err = proc.communicate(timeout=30)
    assert "Traceback" not in err, err


@pytest.mark.parametrize("resent", [0, 1])
def test_a_record_counted_twice_by_a_resend_is_waited_for_until_it_settles(resent):
    """A finished run: the recorder's counts already reach the plant's sample count. Without a
    resend that is the whole record (no wait); after one, a resent sample was counted twice, so
    the launcher also waits for the counts to stop growing (:data:`RESENT_SETTLE_S`).
    """
    from auv_ftc_ros.apps.launcher.supervision import RESENT_SETTLE_S, Recording, Supervisor

    rec = Recording(plant_summary={"samples": "100", "resent": str(resent)})
    sup = Supervisor(rec, fresh_domain())
    try:
        rec.recorded = {
            c.resolve(t.name, ""): 100 + resent for t in c.PER_SAMPLE if t not in c.OPTIONAL
        }
        sup.wait_for_record({"signal": None})
    finally:
        sup.close()
    (wait,) = [e for e in rec.events if e["kind"] == "record_wait"]
    assert wait["complete"] is True
    if resent:
        assert wait["waited_s"] >= RESENT_SETTLE_S
    else:
        assert wait["waited_s"] < RESENT_SETTLE_S  # no spin at all: complete at the first look
