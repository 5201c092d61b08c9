"""Each default stated once: what every node declares equals what the offline builders use, and
every packaged scenario builds the same core objects in ``auv-ftc sim`` and in the nodes (loaded
the way ``ros2 run ... --params-file`` loads it). The python-control keyword meta-test is the
model: one test walks every node instead of one test per parameter.
"""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter

from auv_ftc_ros.builders.node_params import NODE_SPECS, controller_specs
from auv_ftc_ros.builders.offline import build_all
from auv_ftc_ros.builders.scenario import (
    Scenario,
    build_command_path,
    build_controller,
    build_plant,
    build_trajectory,
    config_dirs,
    list_scenarios,
)
from auv_ftc_ros.nodes.actuator_channel import ActuatorChannelNode
from auv_ftc_ros.nodes.controller import ControllerNode
from auv_ftc_ros.nodes.reference import ReferenceNode
from auv_msgs_py.node_tools import values
from auv_plant_sim.plant_node import PlantNode

NODE_CLASSES = {
    "plant": PlantNode,
    "reference": ReferenceNode,
    "actuator_channel": ActuatorChannelNode,
    "controller": ControllerNode,
}


def describe(node: str, obj: object) -> object:
    """A comparable picture of the core object a node builds."""
    if node == "plant":
        d = {k: v for k, v in vars(obj.disturbance).items() if not k.startswith("_")}
        return (
            repr(obj.params),
            obj._x0.tolist(),
            obj.dt,
            repr(obj.limits),
            type(obj.disturbance),
            d,
        )
    if node == "reference":
        return repr(obj)
    if node == "actuator_channel":  # the command path: its chain, link and fail-safe
        axes = [
            (repr(ch.quantizer), repr(ch.dead_zone), ch.tau_max, repr(ch.fault.spec))
            for ch in obj.chain.axes
        ]
        return axes, repr(obj.link.spec), obj.failsafe_tau
    gains = repr(getattr(obj, "gains", None)), repr(getattr(obj, "options", None))
    context = repr(getattr(obj, "context", None))  # a law written against the API (plugin.py)
    return (
        type(obj),
        gains,
        getattr(obj, "control_period", None),
        getattr(obj, "ref_speed", None),
        context,
    )


def core_object(node_name: str, node: object) -> object:
    return {
        "plant": "plant",
        "reference": "traj",
        "actuator_channel": "path",
        "controller": "ctl",
    }[node_name]


def offline_object(scenario: Scenario, node: str) -> object:
    p = scenario.params(node)
    if node == "plant":
        return build_plant(p)
    if node == "reference":
        return build_trajectory(p)
    if node == "actuator_channel":
        return build_command_path(p, scenario.control_period, model_ideal_link=True)
    return build_controller(p, scenario.control_period, p.get("ref_speed"))


def test_every_node_declares_the_offline_defaults(context):
    empty = Scenario.from_yaml("controller: {ros__parameters: {ref_speed: 1.5}}")
    for name, cls in NODE_CLASSES.items():
        extra = {"parameter_overrides": [Parameter("ref_speed", value=1.5)]}
        node = cls(context=context, **(extra if name == "controller" else {}))
        try:
            declared = values(node, node.specs)
            table = {s.name: s.default for s in NODE_SPECS[name]()}
            table.update({"ref_speed": 1.5} if name == "controller" else {})
            assert declared == table, name
            built = getattr(node, core_object(name, node))
            assert describe(name, built) == describe(name, offline_object(empty, name)), name
        finally:
            node.destroy_node()


@pytest.mark.parametrize("scenario_name", list_scenarios())
def test_every_packaged_scenario_loads_identically_in_sim_and_in_the_nodes(context, scenario_name):
    [path] = [d / f"{scenario_name}.yaml" for d in config_dirs()[-1:]]
    scenario = Scenario.load(str(path))
    build_all(scenario)  # valid offline
    for name, cls in NODE_CLASSES.items():
        node = cls(context=context, cli_args=["--ros-args", "--params-file", str(path)])
        try:
            built = getattr(node, core_object(name, node))
            assert describe(name, built) == describe(name, offline_object(scenario, name)), name
        finally:
            node.destroy_node()


@pytest.mark.parametrize("scenario_name", list_scenarios())
def test_ref_speed_in_packaged_files_is_the_reference_top_speed(scenario_name):
    s = Scenario.load(scenario_name)
    cp = s.params("controller")
    if cp.get("type") == "open_loop":
        return
    top = build_trajectory(s.params("reference")).max_speed
    assert cp.get("ref_speed") == pytest.approx(top, rel=1e-12), "the file's ref_speed drifted"


def test_the_controller_table_follows_the_variant():
    practical = {s.name: s.default for s in controller_specs("practical")}
    paper = {s.name: s.default for s in controller_specs("paper")}
    assert practical["options.mu_max"] == [2000.0, 1500.0] and paper["options.mu_max"] == [0.0, 0.0]
    assert set(practical) == set(paper)
