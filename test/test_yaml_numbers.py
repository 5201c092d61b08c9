"""Numbers as engineers write them and keys given once (auv_msgs_py/yaml_io.py): YAML 1.2 floats
(``1e-3``, ``1.0e300``, ``-2E-4``) arrive as floats in every file kind and value the project
reads, integers stay integers, non-finite values stay refused where they were, and a key given
twice is refused with the source and both lines.
"""

from __future__ import annotations

import importlib.util
import math
import os
import shutil
import subprocess
import sys
import time
import types
from pathlib import Path
from typing import Any

import pytest
import yaml

from auv_ftc_ros.apps.campaign.spec import CampaignSpec
from auv_ftc_ros.apps.param_cli import _to_parameter, parse_value
from auv_ftc_ros.apps.scorecard.battery import Battery
from auv_ftc_ros.builders.scenario import Scenario
from auv_msgs_py.params import ScenarioError
from auv_msgs_py.yaml_io import DuplicateKeyError, YamlError, dump_text, load_text, load_value
from auv_plant_sim.vehicle_file import VEHICLE_DIR, load_vehicle
from conftest import fresh_domain, ros_scope

ROOT = Path(__file__).resolve().parents[1]
NUMBERS = {"1e-3": 1e-3, "1.0e300": 1e300, "-2E-4": -2e-4, "1E3": 1e3, "6.0e1": 60.0}
DUPLICATE = r"key 'runs' given twice, at line 2 and at line 4"


def _is_float(value: Any, expected: float) -> bool:
    return type(value) is float and value == expected


@pytest.mark.parametrize("text", NUMBERS)
def test_yaml_1_2_floats_are_floats(text):
    assert _is_float(load_text(text), NUMBERS[text])
    assert _is_float(load_value(text), NUMBERS[text])
    assert yaml.safe_load(text) == text  # PyYAML's own loader is left as it was


def test_other_scalars_read_as_before():
    for text in ("40", "-7", "0x1f", "true", "on", "step", "2001-12-14", "1.0.0", "1e", "~"):
        assert load_text(text) == yaml.safe_load(text), text
    assert type(load_text("40")) is int and type(load_text("40.0")) is float
    assert load_text(".inf") == math.inf and load_text("-.inf") == -math.inf
    assert math.isnan(load_text(".nan"))
    assert load_text("-.5") == -0.5
    assert load_value("") == "" and load_text("") is None


def test_a_key_given_twice_is_refused_with_the_source_and_both_lines():
    with pytest.raises(DuplicateKeyError, match=rf"spec.yaml: {DUPLICATE}"):
        load_text("scenario: paper\nruns: 2\nseed: 1\nruns: 3\n", "spec.yaml")
    with pytest.raises(DuplicateKeyError, match=r"f: key 'b' given twice, at line 2 and at line 3"):
        load_text("a:\n  b: 1\n  b: 2\n", "f")
    # a key a merge brings in may be overridden: that is what a merge is for
    assert load_text("x: &x {a: 1}\ny:\n  <<: *x\n  a: 2\n") == {"x": {"a": 1}, "y": {"a": 2}}


def test_invalid_yaml_names_its_source_and_line():
    with pytest.raises(YamlError, match=r'(?s)my.yaml: not valid YAML: .*in "my.yaml", line 1'):
        load_text("a: [1\n", "my.yaml")
    assert issubclass(YamlError, ScenarioError) and issubclass(YamlError, ValueError)


def test_what_is_written_reads_back_as_it_was():
    data = {"s": "1e-3", "t": "-2E-4", "f": 1e-20, "big": 1e300, "i": 40, "inf": math.inf}
    assert load_text(dump_text(data)) == data
    assert "'1e-3'" in dump_text(data)  # the string is quoted, or it would read as a float


# --- every file kind and value ----------------------------------------------------------------

SCENARIO = """\
/**:
  ros__parameters:
    scenario:
      duration: 1E1
plant:
  ros__parameters:
    initial_state: [0.0, 0.0, -2E-4, 0.0, 0.0, 0.0]
    divergence: {max_position: 1.0e300}
    navigation:
      psi: {noise: 1e-3}
"""


def test_a_scenario_file_reads_yaml_1_2_floats(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(SCENARIO)
    p = Scenario.load(str(path)).params("plant")
    assert _is_float(p.get("navigation.psi.noise"), 1e-3)
    assert _is_float(p.get("divergence.max_position"), 1e300)
    assert p.get("initial_state")[2] == -2e-4
    assert _is_float(Scenario.load(str(path)).duration, 10.0)


def test_a_scenario_file_refuses_a_key_given_twice(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text("/**:\n  ros__parameters:\n    scenario:\n      duration: 5.0\n"
                    "      duration: 9.0\n")  # fmt: skip
    with pytest.raises(DuplicateKeyError, match=rf"{path}: key 'duration' given twice, at line 4 "
                       "and at line 5"):  # fmt: skip
        Scenario.load(str(path))


def test_set_values_read_yaml_1_2_floats_and_refuse_a_key_twice():
    paper = Scenario.load("paper")
    s = paper.with_overrides(
        [
            "plant.navigation.psi.noise=1e-3",
            "plant.divergence.max_position=1.0e300",
            "plant.initial_state=[0, 0, -2E-4, 0, 0, 0]",
        ]
    )
    p = s.params("plant")
    assert _is_float(p.get("navigation.psi.noise"), 1e-3)
    assert _is_float(p.get("divergence.max_position"), 1e300)
    assert p.get("initial_state")[2] == -2e-4
    assert type(s.typed().sections["plant"]["initial_state"][0]) is float  # ints as doubles
    with pytest.raises(DuplicateKeyError, match=r"--set .*: key 'a' given twice, at line 1"):
        paper.with_overrides(["plant.initial_state={a: 1, a: 2}"])
    # a non-finite value stays refused where it was
    with pytest.raises(ScenarioError, match=r"plant.navigation.psi.noise must be finite"):
        paper.with_overrides(["plant.navigation.psi.noise=.inf"]).params("plant").get(
            "navigation.psi.noise"
        )


def _otter_text(**replace: str) -> str:
    text = (VEHICLE_DIR / "otter.yaml").read_text()
    for old, new in replace.items():
        assert old.replace("__", " ") in text, old
        text = text.replace(old.replace("__", " "), new, 1)
    return text


def test_a_vehicle_file_reads_yaml_1_2_floats(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(
        _otter_text(
            **{
                "X_udot:__-5.28": "X_udot: -2E-4",
                "mass:__80.0": "mass: 8.0e1\n  Y_uv: 1.0e300",
                "time_constant:__0.1": "time_constant: 1e-3, rate_limit: .inf",
            }
        )
    )
    v = load_vehicle(str(path))
    assert _is_float(v.hydro.X_udot, -2e-4) and _is_float(v.hydro.mass, 80.0)
    assert _is_float(v.hydro.Y_uv, 1e300)
    assert _is_float(v.thrusters[0].time_constant, 1e-3)
    assert v.thrusters[0].rate_limit == math.inf  # the one field that may be infinite
    path.write_text(_otter_text(**{"X_u:__-77.55": "X_u: -.inf"}))
    with pytest.raises(ValueError, match=r"hydro.X_u must be finite"):
        load_vehicle(str(path))


def test_a_vehicle_file_refuses_a_key_given_twice(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text(_otter_text(**{"Y_v:__-162.5": "Y_v: -162.5\n  X_u: -1.0"}))
    lines = path.read_text().splitlines()
    first, second = (i + 1 for i, line in enumerate(lines) if line.strip().startswith("X_u:"))
    with pytest.raises(
        ValueError, match=rf"key 'X_u' given twice, at line {first} and at line {second}"
    ):
        load_vehicle(str(path))


SPEC = """\
scenario: paper
runs: 2
seed: 1
duration: 6.0e0
converge_tol: 1.0e300
converge_window: [4.0, 6E0]
vary:
  start_offset:
    distance: {uniform: [1e-3, 2.0]}
    heading: {uniform: [-2E-4, 1e-3]}
"""


def test_a_campaign_spec_reads_yaml_1_2_floats_and_refuses_a_key_twice(tmp_path):
    path = tmp_path / "spec.yaml"
    path.write_text(SPEC)
    spec = CampaignSpec.load(path)
    assert _is_float(spec.duration, 6.0) and _is_float(spec.converge_tol, 1e300)
    offset = spec.document["vary"]["start_offset"]
    assert offset["distance"]["uniform"] == [1e-3, 2.0]
    assert offset["heading"]["uniform"] == [-2e-4, 1e-3]
    assert all(type(v) is float for v in offset["heading"]["uniform"])
    path.write_text(SPEC.replace("duration:", "runs: 3\nduration:"))
    with pytest.raises(DuplicateKeyError, match=rf"{path}: {DUPLICATE}"):
        CampaignSpec.load(path)


def test_a_battery_reads_yaml_1_2_floats_and_refuses_a_key_twice(tmp_path):
    text = (ROOT / "test" / "scorecard_mini.yaml").read_text()
    text = text.replace("converge_tol: 50.0", "converge_tol: 5.0e1", 1)
    text = text.replace("distance: {uniform: [1.0, 2.0]}", "distance: {uniform: [1e-3, 2E0]}")
    text = text.replace("settle_s_p95: {max: 5.0}", "settle_s_p95: {max: 1.0e300}")
    text = text.replace("quick: {duration: 4.0,", "quick: {duration: 4.0e0,")
    path = tmp_path / "mine.yaml"
    path.write_text(text)
    near = Battery.load(str(path)).cells[0]
    assert _is_float(near.spec["converge_tol"], 50.0)
    assert near.spec["vary"]["start_offset"]["distance"]["uniform"] == [1e-3, 2.0]
    assert _is_float(near.quick["duration"], 4.0)
    assert any(1e300 in vars(b).values() for b in near.envelope), near.envelope
    path.write_text(text.replace("battery: mini\n", "battery: mini\nbattery: mini2\n"))
    lines = path.read_text().splitlines()
    at = lines.index("battery: mini") + 1
    with pytest.raises(
        DuplicateKeyError, match=rf"key 'battery' given twice, at line {at} and at line {at + 1}"
    ):
        Battery.load(str(path))


@pytest.mark.parametrize("text", ["1e-3", "1.0e300", "-2E-4"])
def test_param_set_values_are_doubles(text):
    from rcl_interfaces.msg import ParameterType

    assert _is_float(parse_value(text), NUMBERS[text])
    msg = _to_parameter("link.loss", text, ParameterType.PARAMETER_DOUBLE)
    assert msg.value.type == ParameterType.PARAMETER_DOUBLE
    assert msg.value.double_value == NUMBERS[text]


def test_param_set_values_keep_integers_and_strings_and_refuse_a_key_twice():
    assert type(parse_value("40")) is int and parse_value("step") == "step"
    assert parse_value("[1e-3, -2E-4]") == [1e-3, -2e-4]
    assert parse_value("[1") == "[1"  # not YAML: the string as written, as ros2 param set does
    with pytest.raises(DuplicateKeyError, match=r"key 'a' given twice, at line 1 and at line 1"):
        parse_value("{a: 1, a: 2}")


def test_auv_ftc_param_set_sends_1e_2_as_a_double_to_a_running_node():
    """``auv-ftc param set /actuator_channel link.loss 1e-2`` (the issue's words) on a live node:
    accepted, and the node holds the double 0.01.
    """
    from auv_ftc_ros.nodes.actuator_channel import ActuatorChannelNode

    domain = fresh_domain()
    with ros_scope(domain) as ros:
        node = ros.node(ActuatorChannelNode)
        executor = ros.executor()
        executor.add_node(node)
        cmd = [sys.executable, "-m", "auv_ftc_ros.apps.cli", "param", "set", "/actuator_channel",
               "link.loss", "1e-2", "--timeout", "30"]  # fmt: skip
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        deadline = time.monotonic() + 120.0
        while proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)  # the node answers the CLI's service calls
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate(timeout=10)
        assert proc.returncode == 0 and b"Set parameter successful" in out, err
        assert _is_float(node.get_parameter("link.loss").value, 0.01)


def _launch_module(monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    """``sil.launch.py`` with stand-ins for ``launch`` and ``launch_ros`` (not installed here):
    a LaunchConfiguration reads the context, a Node records its arguments.
    """

    class Config:
        def __init__(self, name: str) -> None:
            self.name = name

        def perform(self, context: dict[str, str]) -> str:
            return context[self.name]

    def stub(name: str, **attrs: Any) -> None:
        monkeypatch.setitem(sys.modules, name, types.SimpleNamespace(**attrs))

    stub("launch", LaunchDescription=list)
    stub("launch.actions", DeclareLaunchArgument=dict, OpaqueFunction=dict)
    stub("launch.substitutions", LaunchConfiguration=Config, PathJoinSubstitution=list)
    stub("launch_ros.actions", Node=dict)
    stub("launch_ros.substitutions", FindPackageShare=str)
    path = ROOT / "src" / "auv_ftc_ros" / "launch" / "sil.launch.py"
    spec = importlib.util.spec_from_file_location("sil_launch", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_launch_file_reads_yaml_1_2_floats_and_refuses_a_key_twice(tmp_path, monkeypatch):
    launch = _launch_module(monkeypatch)
    path = tmp_path / "params.yaml"
    path.write_text(SCENARIO)
    context = {"params_file": str(path), "mode": "lockstep", "namespace": "", "local": "true"}
    nodes = {n["name"]: n["parameters"][0] for n in launch._nodes(context)}
    assert _is_float(nodes["plant"]["navigation.psi.noise"], 1e-3)
    assert _is_float(nodes["plant"]["divergence.max_position"], 1e300)
    assert nodes["plant"]["initial_state"][2] == -2e-4
    assert _is_float(nodes["controller"]["scenario.duration"], 10.0)
    shutil.copy(path, tmp_path / "twice.yaml")
    (tmp_path / "twice.yaml").write_text(SCENARIO + "plant:\n  ros__parameters: {}\n")
    context["params_file"] = str(tmp_path / "twice.yaml")
    with pytest.raises(DuplicateKeyError, match=r"key 'plant' given twice, at line 5 and at line"):
        launch._nodes(context)
