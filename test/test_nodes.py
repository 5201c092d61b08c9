"""Nodes in-process (own rclpy Context): declared parameters, refused changes, live changes."""

import math
import os
import re
import subprocess
import sys

import pytest
from rclpy.parameter import Parameter

from auv_ftc_ros.nodes.actuator_channel import ActuatorChannelNode
from auv_ftc_ros.nodes.controller import ControllerNode
from auv_ftc_ros.nodes.foxglove import FoxgloveNode
from auv_ftc_ros.nodes.recorder import RecorderNode
from auv_ftc_ros.nodes.reference import ReferenceNode
from auv_plant_sim.plant_node import PlantNode
from conftest import fresh_domain, undestroyed


def _snapshot(node):
    return {n: node.get_parameter(n).value for n in node._parameters}


def _refused(node, name, value, match):
    before = _snapshot(node)
    [res] = node.set_parameters([Parameter(name, value=value)])
    assert not res.successful, f"{name}={value!r} was accepted"
    assert match.lower() in res.reason.lower(), res.reason
    after = _snapshot(node)
    assert {
        k: list(v) if hasattr(v, "tolist") or isinstance(v, tuple) else v for k, v in after.items()
    } == {
        k: list(v) if hasattr(v, "tolist") or isinstance(v, tuple) else v for k, v in before.items()
    }


@pytest.fixture
def channel(context):
    node = ActuatorChannelNode(context=context)
    yield node
    node.destroy_node()


@pytest.fixture
def controller(context):
    node = ControllerNode(context=context, parameter_overrides=[Parameter("ref_speed", value=6.28)])
    yield node
    node.destroy_node()


@pytest.mark.parametrize(
    ("name", "value", "match"),
    [
        ("quantizer.delta", [1.2, 0.2], "delta must lie in (0, 1)"),
        ("quantizer.delta", [0.0, 0.2], "delta must lie in (0, 1)"),
        ("quantizer.u_min", [math.nan, 5.0], "must be finite"),
        ("quantizer.type", "fancy", "quantizer.type must be one of hysteresis"),
        ("dead_zone.b_left", [20.0, -5.0], "dead_zone.b_left = 20.0 must be <= dead_zone.b_right"),
        ("dead_zone.a_right", [0.0, 1.2], "dead_zone.a_right and a_left"),
        ("fault.u.loe", 1.5, "out of range"),
        ("fault.u.loe", 0.0, "loe"),
        ("fault.r.bias", math.inf, "must be finite"),
        ("fault.u.profile", "wobble", "profile"),
        ("fault.u.loe", "half", "type"),
        ("failsafe.timeout", 0.0, "out of range"),
        ("scenario.control_period", 0.02, "read-only"),
        ("body_frame", "x", "read-only"),
    ],
)
def test_channel_refuses_with_a_reason_and_keeps_its_values(channel, name, value, match):
    _refused(channel, name, value, match)


@pytest.mark.parametrize(
    ("name", "value", "match"),
    [
        ("k12", [0.25, 0.3], "condition (50)"),
        ("k22", [0.6, 0.5], "condition (51)"),
        ("iota", -1.0, "must be > 0"),
        ("k11", [2.0, math.nan], "must be finite"),
        ("options.integrator", "rk4", "integrator must be one of"),
        ("options.mu_max", [-1.0, 10.0], "mu_max"),
        ("nodes", 16, "read-only"),
        ("variant", "paper", "read-only"),
        ("type", "pid", "read-only"),
    ],
)
def test_controller_refuses_with_a_reason_and_keeps_its_values(controller, name, value, match):
    _refused(controller, name, value, match)


def test_live_changes_take_effect(channel, controller):
    res = channel.set_parameters_atomically(
        [Parameter("fault.u.loe", value=0.5), Parameter("fault.u.enabled", value=True)]
    )
    assert res.successful
    out = channel.path.chain.apply(0.0, (100.0, 0.0))
    assert out.tau[0] == pytest.approx(0.5 * out.dead_zone[0])
    assert channel.set_parameters([Parameter("quantizer.type", value="none")])[0].successful
    assert channel.path.chain.apply(0.0, (100.0, 0.0)).q[0] == 100.0
    w_before = controller.ctl.w.copy()
    assert controller.set_parameters([Parameter("k21", value=[7.0, 2.5])])[0].successful
    assert controller.ctl.gains.k21 == (7.0, 2.5)
    assert (controller.ctl.w == w_before).all()  # estimates kept across a retune
    # a parameter the node does not own passes through (conventions: accept use_sim_time)
    assert controller.set_parameters([Parameter("use_sim_time", value=True)])[0].successful


def test_every_parameter_is_described(ros, channel, controller):
    plant, ref = ros.node(PlantNode), ros.node(ReferenceNode)
    for node in (plant, ref, channel, controller):
        for spec in node.specs:
            d = node.describe_parameter(spec.name)
            assert d.description, f"{node.get_name()}.{spec.name} has no description"
    assert plant.describe_parameter("mass").read_only
    assert channel.describe_parameter("fault.u.loe").floating_point_range[0].to_value == 1.0


def test_bad_params_file_value_stops_the_node_with_a_reason(context):
    with pytest.raises(ValueError, match=r"b_left = 30\.0 must be <= dead_zone\.b_right"):
        ActuatorChannelNode(
            context=context, parameter_overrides=[Parameter("dead_zone.b_left", value=[30.0, 30.0])]
        )
    with pytest.raises(ValueError, match="ref_speed"):
        ControllerNode(context=context)


@pytest.mark.parametrize(
    ("cls", "name", "value", "match"),
    [
        (PlantNode, "realtime.enabled", True, "realtime.enabled in lock-step"),
        (ReferenceNode, "trajectory.type", "spiral", "trajectory.type"),
        (ActuatorChannelNode, "quantizer.type", "fancy", "quantizer.type"),
        (ControllerNode, "ref_speed", -1.0, "ref_speed"),
        (RecorderNode, "topics", ["auv/nothing"], "unknown topics"),
        (FoxgloveNode, "relay.rate", 0.0, "relay.rate"),
    ],
)
def test_a_node_whose_init_raises_is_destroyed_before_the_error_goes_on(
    context, cls, name, value, match
):
    """No half-built node is left for the garbage collector (auv_msgs_py.lifecycle): every node
    class's ``__init__`` destroys it before its error propagates.
    """
    before = undestroyed()
    with pytest.raises(ValueError, match=match):  # rclpy's range check too: node_tools.declare
        cls(context=context, parameter_overrides=[Parameter(name, value=value)])
    assert undestroyed() == before


def test_an_override_out_of_the_descriptor_range_is_a_value_error_naming_it(context):
    """rclpy refuses an override outside a descriptor's range with its own exception, which
    names neither the parameter nor the range; ``declare`` says both, as a ValueError.
    """
    with pytest.raises(
        ValueError, match=r"fault\.u\.loe: out of range, must lie in \[0\.0, 1\.0\]"
    ):
        ActuatorChannelNode(
            context=context, parameter_overrides=[Parameter("fault.u.loe", value=1.5)]
        )


def test_a_node_process_with_an_out_of_range_override_exits_1_with_its_reason(tmp_path):
    """``ros2 run auv_ftc_ros actuator_channel --ros-args -p failsafe.timeout:=0.0``: one
    ``[FATAL]`` line with the parameter and its range, exit 1, no traceback.
    """
    env = {**os.environ, "ROS_DOMAIN_ID": str(fresh_domain())}
    cmd = [sys.executable, "-m", "auv_ftc_ros.nodes.actuator_channel"]
    res = subprocess.run(
        [*cmd, "--ros-args", "-p", "failsafe.timeout:=0.0"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    out = res.stdout + res.stderr
    assert res.returncode == 1, out
    assert re.search(r"^\[FATAL\] failsafe\.timeout: out of range, must lie in \[", out, re.M), out
    assert "Traceback" not in out, out


def test_nonfinite_or_stale_mu_never_reaches_the_plant(channel):
    from auv_msgs_py.cdr import pack_clock, pack_wrench, unpack_wrench

    sent = []
    channel.pub_tau.publish = lambda data: sent.append(unpack_wrench(data))
    channel._on_mu(pack_wrench(10_000_000, (math.nan, 5.0), b"base_link"))
    assert sent == [(10_000_000, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0))]
    assert channel.failsafe and channel.stats["nonfinite_mu"] == 1
    # a valid mu ends the fail-safe
    channel._on_mu(pack_wrench(20_000_000, (100.0, 50.0), b"base_link"))
    assert not channel.failsafe and math.isfinite(sent[-1][1][0]) and sent[-1][1][0] > 0.0
    # stale: a sample announced on /clock with no mu for longer than the timeout
    channel._on_clock(pack_clock(30_000_000))
    channel._waiting_since -= int(2e9)
    channel._watchdog()
    assert sent[-1] == (30_000_000, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)) and channel.failsafe
    # while in fail-safe, each new sample is answered at once
    channel._on_clock(pack_clock(40_000_000))
    assert sent[-1][0] == 40_000_000


def test_a_resent_sample_changes_nothing(ros, channel, controller):
    """Lost first messages are recovered by resending the sample; every node computes a stamp
    once and answers a repeat with what it already sent (no double adaptive-law step)."""
    from auv_msgs_py.cdr import (
        pack_clock,
        pack_odometry,
        pack_reference,
        pack_wrench,
        unpack_odometry,
        unpack_reference,
        unpack_wrench,
    )

    # plant: resends the current sample when its tau does not come
    plant = ros.node(
        PlantNode,
        parameter_overrides=[Parameter("initial_state", value=[1.0, 2.0, 0.3, 0.5, 0.0, 0.0])],
    )
    ref = ros.node(ReferenceNode)
    sent = []
    plant.pub_odom.publish = lambda data: sent.append(unpack_odometry(data))
    plant.start()
    plant._sample_sent_at -= 2 * plant.RESEND_AFTER_NS
    plant._resend_if_stalled()
    assert len(sent) == 2 and sent[0] == sent[1] and plant.stats["resent"] == 1
    # reference: a repeated clock resends both references
    refs = []
    ref.pub.publish = lambda data: refs.append(unpack_reference(data)[0])
    ref._on_clock(pack_clock(0))
    ref._on_clock(pack_clock(0))
    assert refs == [0, 10_000_000, 0, 10_000_000]
    # controller: the second odometry of a stamp computes nothing
    mus = []
    controller.pub_mu.publish = lambda data: mus.append(unpack_wrench(data))
    odom = pack_odometry(0, [-20.0, 90.0, 0.0, 0.0, 0.0, 0.0], b"odom", b"base_link")
    controller._on_ref(pack_reference(0, (0.0, 100.0), (6.28, 0.0), (0.0, -0.39), b"odom"))
    controller._on_odom(odom)
    w = controller.ctl.w.copy()
    controller._on_ref(pack_reference(0, (0.0, 100.0), (6.28, 0.0), (0.0, -0.39), b"odom"))
    controller._on_odom(odom)
    assert len(mus) == 1 and (controller.ctl.w == w).all()
    # channel: a repeated clock for an answered sample repeats the same tau
    taus = []
    channel.pub_tau.publish = lambda data: taus.append(data)
    channel._on_clock(pack_clock(0))
    channel._on_mu(pack_wrench(0, (mus[0][1][0], mus[0][1][5]), b"base_link"))
    channel._on_clock(pack_clock(0))
    assert len(taus) == 2 and taus[0] == taus[1]


def test_a_plant_of_the_truth_refuses_a_navigation_error_live(context):
    plant = PlantNode(context=context)
    try:
        assert plant.pub_truth is None  # auv/odometry is the truth
        _refused(plant, "navigation.psi.noise", 0.01, "reads the truth")
    finally:
        plant.destroy_node()


def test_the_plant_measures_a_sample_once_and_takes_a_navigation_fault_live(context):
    """A resend publishes the same measurement (no second draw); the heading stuck set live
    holds the last delivered heading from the next sample on, to the bit.
    """
    from auv_msgs_py.cdr import unpack_odometry

    overrides = [Parameter("navigation.preset", value="nav_grade")]
    plant = PlantNode(context=context, parameter_overrides=overrides)
    try:
        sent, truths = [], []
        plant.pub_odom.publish = lambda data: sent.append(unpack_odometry(data))
        plant.pub_truth.publish = lambda data: truths.append(unpack_odometry(data))
        plant.start()
        plant._sample_sent_at -= 2 * plant.RESEND_AFTER_NS
        plant._resend_if_stalled()
        assert sent[0] == sent[1] and truths[0] == truths[1] and sent[0][1] != truths[0][1]
        res = plant.set_parameters([Parameter("navigation.psi.fault.mode", value="stuck")])[0]
        assert res.successful, res.reason
        for _ in range(3):
            plant._advance((100.0, 10.0))
        assert [s[0] for s in sent] == [0, 0, 10_000_000, 20_000_000, 30_000_000]
        assert all(s[1][2] == sent[0][1][2] for s in sent[2:])  # stuck from the next sample
        assert len({t[1][2] for t in truths}) > 1  # while the truth turns
        assert sent[2][1][0] != sent[0][1][0]  # the other quantities go on
    finally:
        plant.destroy_node()


def _supervisor() -> object:
    from auv_ftc_ros.apps.launcher.supervision import Recording, Supervisor

    return Supervisor(Recording(), fresh_domain())


def _param_client() -> object:
    from auv_ftc_ros.apps.param_cli import _Client

    return _Client("/plant", 1.0, fresh_domain())


@pytest.mark.parametrize("make", [_supervisor, _param_client], ids=["supervisor", "param_cli"])
def test_a_tool_whose_init_fails_leaves_no_node_or_context(monkeypatch, make):
    """The launcher's supervisor and ``auv-ftc param``'s client make a context, a node and an
    executor in their ``__init__``; one that raises after the node is made takes down what it
    made before the error goes on (auv_msgs_py.lifecycle.close).
    """
    from rclpy.executors import Executor

    def refuse(self, node):
        raise RuntimeError("add_node refused")

    before = undestroyed()
    monkeypatch.setattr(Executor, "add_node", refuse)
    with pytest.raises(RuntimeError, match="add_node refused"):
        make()
    assert undestroyed() == before
