"""The message contract: converters and the hand-written CDR agree with rclpy."""

import random

import pytest
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_msgs_py import cdr, contract
from auv_msgs_py.convert import (
    clock_msg,
    labelled_msg,
    labelled_values,
    ns_from_stamp,
    odometry_msg,
    pair_from_wrench,
    reference_from_msg,
    reference_msg,
    stamp_from_ns,
    state_from_odometry,
    wrench_msg,
)
from auv_msgs_py.node_tools import msg_class
from auv_msgs_py.state import measured_state

FRAMES = ["", "a", "odom", "base_link", "a_longer_frame_name_17"]


def _state(rng):
    return [
        rng.uniform(-1e3, 1e3),
        rng.uniform(-1e3, 1e3),
        rng.uniform(-50, 50),
        rng.uniform(-20, 20),
        rng.uniform(-5, 5),
        rng.uniform(-3, 3),
    ]


def test_stamps_carry_integer_nanoseconds_exactly():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 40_000_000_000, 123_456_789_012_345):
        assert ns_from_stamp(stamp_from_ns(ns)) == ns


@pytest.mark.parametrize("frame", FRAMES)
def test_odometry_round_trip_and_cdr(frame):
    rng = random.Random(len(frame))
    for _ in range(20):
        st = _state(rng)
        ns = rng.randrange(0, 10**12)
        msg = odometry_msg(ns, st, frame, "base_link")
        assert state_from_odometry(msg) == measured_state(st)  # the same numbers offline sees
        raw = cdr.pack_odometry(ns, st, frame.encode(), b"base_link")
        assert len(raw) == len(serialize_message(msg))
        back = deserialize_message(raw, Odometry)
        assert back.header.frame_id == frame and back.child_frame_id == "base_link"
        assert state_from_odometry(back) == state_from_odometry(msg)
        assert cdr.unpack_odometry(serialize_message(msg)) == (ns, state_from_odometry(msg))


@pytest.mark.parametrize("frame", FRAMES)
def test_wrench_reference_clock_cdr(frame):
    rng = random.Random(7)
    ns = rng.randrange(0, 10**12)
    pair = (rng.uniform(-1e4, 1e4), rng.uniform(-1e4, 1e4))
    back = deserialize_message(cdr.pack_wrench(ns, pair, frame.encode(), 3.5), WrenchStamped)
    assert pair_from_wrench(back) == pair and back.wrench.force.y == 3.5
    assert ns_from_stamp(back.header.stamp) == ns and back.header.frame_id == frame
    got_ns, w = cdr.unpack_wrench(serialize_message(wrench_msg(ns, pair, frame)))
    assert got_ns == ns and (w[0], w[5]) == pair
    pos, vel, acc = (1.25, -2.5), (3.0, 4.5), (-0.125, 9.0)
    msg = reference_msg(ns, pos, vel, acc, frame)
    assert reference_from_msg(msg) == (pos, vel, acc)
    back = deserialize_message(
        cdr.pack_reference(ns, pos, vel, acc, frame.encode()), MultiDOFJointTrajectory
    )
    assert reference_from_msg(back) == (pos, vel, acc) and back.joint_names == ["eta_d"]
    assert cdr.unpack_reference(serialize_message(msg)) == (ns, pos, vel, acc)
    assert cdr.pack_clock(ns) == serialize_message(clock_msg(ns))
    assert cdr.unpack_clock(serialize_message(clock_msg(ns))) == ns
    assert ns_from_stamp(deserialize_message(cdr.pack_clock(ns), Clock).clock) == ns


def test_labelled_vectors():
    fields = contract.INTERNALS_FIELDS
    vals = [float(i) * 1.5 for i in range(len(fields))]
    assert labelled_values(labelled_msg(fields, vals)) == dict(zip(fields, vals, strict=True))
    raw = cdr.pack_labelled(",".join(fields).encode(), vals)
    assert labelled_values(deserialize_message(raw, Float64MultiArray)) == dict(
        zip(fields, vals, strict=True)
    )
    with pytest.raises(ValueError, match="labels"):
        labelled_msg(["a"], [1.0, 2.0])


def test_contract_is_complete():
    names = [t.name for t in contract.RECORDED]
    assert len(names) == len(set(names))
    for t in contract.TOPICS:
        assert t.publisher in (*contract.NODES, "all")
        assert set(t.subscribers) <= set(contract.NODES)
        assert t.description
        # relative, so a namespace moves the graph; the clock is the one absolute name
        assert t.name.startswith("/") == (t is contract.CLOCK), t.name
    for t in contract.RECORDED:
        cls = msg_class(t.type_name)  # every type name is a real message
        assert cls.__name__ == t.type_name.rsplit("/", 1)[1]
    assert contract.DATA_QOS.depth == 1000 and contract.DATA_QOS.reliable
    assert set(contract.PER_SAMPLE) < set(contract.TOPICS)


def test_names_resolve_under_a_namespace():
    assert contract.resolve(contract.ODOMETRY.name) == "/auv/odometry"
    assert contract.resolve(contract.ODOMETRY.name, "auv1") == "/auv1/auv/odometry"
    assert contract.resolve(contract.DIAGNOSTICS.name, "/auv1/") == "/auv1/diagnostics"
    assert contract.resolve(contract.CLOCK.name) == "/clock"
    assert contract.resolve(contract.CLOCK.name, "auv1") == "/auv1/clock"
    assert contract.resolve("/parameter_events", "auv1") == "/parameter_events"
    assert contract.resolve("plant", "a/b") == "/a/b/plant"
    assert contract.clock_remap("") == []
    assert contract.clock_remap("auv2") == ["-r", "/clock:=/auv2/clock"]
    for bad in ("1auv", "a-b", "a//b", "a b"):
        with pytest.raises(ValueError, match="invalid namespace"):
            contract.normalize_namespace(bad)


def test_run_record_keys():
    keys = contract.series_keys(["s1", "w_norm"])
    assert keys[: len(contract.SERIES_SIGNALS)] == list(contract.SERIES_SIGNALS)
    assert keys[len(contract.SERIES_SIGNALS) :] == ["s1_1", "s1_2", "w_norm_1", "w_norm_2"]
    # a plug-in's own pairs follow the built-ins' ones, by name
    keys = contract.series_keys(["zeta", "s1", "gain"])
    assert keys[len(contract.SERIES_SIGNALS) :] == [
        "s1_1",
        "s1_2",
        "gain_1",
        "gain_2",
        "zeta_1",
        "zeta_2",
    ]
    for bad in ("not a name", "stamp_s"):
        with pytest.raises(ValueError, match="identifier that no recorded signal has"):
            contract.series_keys([bad])


def test_internals_messages_keep_the_built_in_layout_and_carry_any_other():
    label, row = contract.internals_message(1.5, {"s1": (1.0, 2.0)})
    assert label == contract.INTERNALS_LABEL and row[:3] == [1.5, 1.0, 2.0]
    assert len(row) == len(contract.INTERNALS_FIELDS) and all(v != v for v in row[3:])  # NaN
    label, row = contract.internals_message(2.0, {"s1": (1.0, 2.0), "kappa": (3.0, 4.0)})
    assert label == b"stamp_s,s1_1,s1_2,kappa_1,kappa_2" and row == [2.0, 1.0, 2.0, 3.0, 4.0]


def test_the_run_record_row_is_in_the_order_of_its_signal_names():
    """``series_row`` (every loop's row) puts each signal where ``SERIES_SIGNALS`` names it."""
    from types import SimpleNamespace

    from auv_msgs_py.contract import LINK_FIELDS, SERIES_SIGNALS, series_row

    chain = SimpleNamespace(
        q=("q_u", "q_r"),
        dead_zone=("tau_f_u", "tau_f_r"),
        tau=("tau_u", "tau_r"),
        faults=(
            SimpleNamespace(gamma="gamma_u", chi="chi_u"),
            SimpleNamespace(gamma="gamma_r", chi="chi_r"),
        ),
    )
    row = series_row(
        "t",
        ("x", "y", "psi", "u", "v", "r"),
        ("x1", "y1"),
        ("x_d", "y_d"),
        ("mu_u", "mu_r"),
        chain,
        ("d_u", "d_v", "d_r"),
        LINK_FIELDS,
    )
    assert row == SERIES_SIGNALS
