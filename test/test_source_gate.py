"""The race of a publisher discovered before its node's name (docs/security.md): samples of a
friend whose name the graph does not know yet are held and delivered, never taken for a
stranger's; a stranger is still dropped and named; nothing unverified is ever delivered.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

from auv_msgs_py import contract as c
from auv_msgs_py.cdr import pack_wrench, unpack_wrench
from auv_msgs_py.node_tools import SourceGuard, diagnostics_publisher, init_context, publisher
from auv_msgs_py.source_gate import (
    UNKNOWN_NODE_NAME,
    UNKNOWN_NODE_NAMESPACE,
    Endpoint,
    SourceGate,
)
from conftest import fresh_domain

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
    ctx = rclpy.Context()
    init_context(ctx, fresh_domain())
    try:
        pub_node = rclpy.create_node("actuator_channel", context=ctx)
        sub_node = rclpy.create_node("plant", context=ctx)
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
        ex = SingleThreadedExecutor(context=ctx)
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
        ex.shutdown()
        guard.close()
        sub_node.destroy_node()
        pub_node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
