import numpy as np
import pytest

from auv_ftc_ros.builders.offline import configure, run_offline
from auv_ftc_ros.builders.scenario import Scenario, ScenarioError, flatten, list_scenarios


def test_paper_scenario_is_section_iv(paper):
    assert paper.duration == 200.0 and paper.control_period == 0.01
    pl, ch, ct = paper.params("plant"), paper.params("actuator_channel"), paper.params("controller")
    assert pl.values["mass"] == [200.0, 250.0, 80.0]
    assert pl.values["damping"] == [70.0, 100.0, 50.0]
    assert ch.values["fault.u.start"] == 40.0 and ch.values["fault.r.loe"] == 0.7
    assert ch.values["fault.u.bias"] == 30.0
    assert ch.values["dead_zone.b_right"] == [10.0, 10.0]
    assert ct.values["k21"] == [6.0, 2.0] and ct.values["gamma"] == 120.0


def test_every_packaged_scenario_builds_and_runs_briefly():
    names = list_scenarios()
    assert "paper" in names
    for name in names:
        run = run_offline(configure(Scenario.load(name), duration=0.5))
        assert len(run.result.series["t"]) == 50, name


def test_flatten_like_rcl():
    assert flatten({"a": {"b": 1, "c": {"d": 2}}, "e": 3}) == {"a.b": 1, "a.c.d": 2, "e": 3}


def test_overrides_and_their_errors(paper):
    s = paper.with_overrides(["controller.k11=[3, 3]", "scenario.duration=5", "plant.dt=0.002"])
    assert s.params("controller").values["k11"] == [3, 3]
    assert s.duration == 5.0
    assert paper.duration == 200.0  # the original is untouched
    with pytest.raises(ScenarioError, match=r"node\.name=value"):
        paper.with_overrides(["k11"])
    with pytest.raises(ScenarioError, match="unknown node"):
        paper.with_overrides(["contoller.k11=1"])


@pytest.mark.parametrize(
    ("assignment", "match"),
    [
        ("controller.k13=[1,1]", r"unknown parameter.*k13 \(did you mean k\d\d\?\)"),
        ("controller.k12=[0.2,0.3]", r"condition \(50\)"),
        ("controller.k22=[0.5,0.6]", r"condition \(51\)"),
        ("controller.iota=abc", "must be a number"),
        ("actuator_channel.quantizer.delta=[1.2,0.2]", "delta must lie in"),
        ("actuator_channel.dead_zone.b_left=[20.0,-5.0]", "b_left = 20.0 must be <= dead_zone"),
        ("actuator_channel.fault.u.loe=0", "loe"),
        ("plant.mass=[200, 250]", "list of 3"),
        ("reference.trajectory.type=spiral", r"reference\.trajectory\.type must be one of circle"),
        ("controller.type=pid", r"unknown controller 'pid'; installed: fxtnn, baseline"),
        ("controller.options.integrator=rk45", r"controller\.options\.integrator must be one of"),
        ("actuator_channel.fault.u.loe=1.5", r"fault\.u\.loe = 1\.5 is outside \[0\.0, 1\.0\]"),
        ("plant.disturbance.type=storm", r"plant\.disturbance\.type must be one of none"),
    ],
)
def test_bad_parameters_are_refused_with_a_reason(paper, assignment, match):
    with pytest.raises(ScenarioError, match=match):
        run_offline(configure(paper, duration=0.1, overrides=[assignment]))


def test_yaml_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("plant:\n  ros__parameters: {dt: [1,\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        Scenario.load(str(bad))
    bad.write_text("planet:\n  ros__parameters: {}\n")
    with pytest.raises(ScenarioError, match="unknown node"):
        Scenario.load(str(bad))
    with pytest.raises(ScenarioError, match="no scenario named"):
        Scenario.load("nonexistent")
    assert (
        Scenario.from_yaml(paper_yaml := Scenario.load("paper").to_yaml()).sections
        == Scenario.load("paper").sections
    )
    assert paper_yaml


def test_paper_saturated_is_the_paper_scenario_with_a_saturated_actuator(paper):
    sat = Scenario.load("paper_saturated")
    assert sat.params("actuator_channel").get("saturation") == [2000.0, 1500.0]
    assert paper.params("actuator_channel").get("saturation") == [0.0, 0.0]
    for node, values in sat.sections.items():
        for key, value in values.items():
            if key not in ("saturation", "scenario.name"):
                assert paper.sections[node][key] == value, (node, key)
    assert {n: set(v) for n, v in sat.sections.items()} == {
        n: set(v) for n, v in paper.sections.items()
    }


def test_the_scored_point_is_the_scenarios_not_the_controllers(paper):
    """The metrics' hand point is scenario.hand_offset whatever l the controller uses."""
    short = configure(paper, duration=2.0)
    base = run_offline(short).result.series
    moved = run_offline(short.with_overrides(["controller.l=0.5"])).result.series
    for s in (base, moved):
        expected = s["x"] + 0.12 * np.cos(s["psi"])
        assert np.array_equal(s["x1"], expected)
    own = run_offline(short.with_overrides(["scenario.hand_offset=0.3"])).result.series
    assert np.array_equal(own["x1"], own["x"] + 0.3 * np.cos(own["psi"]))
