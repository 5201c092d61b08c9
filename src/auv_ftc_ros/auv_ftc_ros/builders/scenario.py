"""Scenario files (ROS 2 params-file YAML) and the builders that turn parameters into core objects.

A scenario file has one section per node, ``node_name: ros__parameters: {...}``, plus ``/**`` for
parameters every node shares (``scenario.duration`` and friends). Nested mappings flatten to
dotted names exactly as rcl does, so the same file configures ``auv-ftc sim`` and the ROS nodes
(``--ros-args --params-file``). Every builder reads its keys through the node's parameter table
(:mod:`auv_ftc_ros.builders.node_params`, :mod:`auv_plant_sim.config`), which checks each value and
knows each default; a name no table has is refused with a suggestion (:func:`check_known`).
"""

from __future__ import annotations

import copy
import functools
import math
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from auv_ftc_ros.builders.node_params import NODE_SPECS, controller_specs
from auv_ftc_ros.builders.plugins import build_plugin, on_refresh
from auv_ftc_ros.core.actuator_chain import ActuatorAxis, ActuatorChain
from auv_ftc_ros.core.command_path import CommandPath
from auv_ftc_ros.core.controllers.base import Controller
from auv_ftc_ros.core.controllers.fxtnn import VARIANTS
from auv_ftc_ros.core.controllers.plugin import ControllerContext
from auv_ftc_ros.core.dead_zone import DeadZone
from auv_ftc_ros.core.faults import ChannelFault, FaultSpec
from auv_ftc_ros.core.link import BurstSpec, LinkModel, LinkSpec
from auv_ftc_ros.core.quantizer import make_quantizer
from auv_ftc_ros.core.trajectories import Circle, Lemniscate, StraightLine, Trajectory, WaypointPath
from auv_msgs_py import contract
from auv_msgs_py.contract import CHANNELS, NODES
from auv_msgs_py.hull import hull_from
from auv_msgs_py.params import (
    FOREIGN_PARAMETERS,
    Params,
    ParamSpec,
    ScenarioError,
    check_timing,
    check_value,
    dataclass_from,
    refusing,
    spec_table,
)
from auv_msgs_py.yaml_io import dump_text, load_text, load_value
from auv_plant_sim.config import (
    plant_fault_onset,
    plant_from_params,
    plant_specs,
    vehicle_from_params,
)
from auv_plant_sim.navigation import NAV_PRESETS
from auv_plant_sim.simulator import PlantSimulator
from auv_plant_sim.vehicle_file import load_vehicle, vehicle_yaml

SHARED = "/**"
# what a controller knows of the hull: Section IV's values, the plant's defaults
# the comparison controller runs with a static quantizer (docs/controller.md, baseline)
CONTROLLER_PRESETS: dict[str, dict[str, Any]] = {
    "baseline": {"actuator_channel.quantizer.type": "logarithmic"},
}


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings to dotted names, as rcl flattens a params file."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


@functools.cache
def _table(
    node: str, variant: str, vehicle: str = "paper", navigation: str = "perfect"
) -> dict[str, ParamSpec]:
    """A node's table by name (built once: the specs are frozen and nobody changes the dict;
    the controller's again when the installed controllers are looked up again). The
    controller's follows its variant, the plant's its vehicle (each actuator's fault) and its
    navigation preset (the defaults of each quantity's error).
    """
    if node == "controller":
        return spec_table(controller_specs(variant))
    if node == "plant":
        return spec_table(plant_specs(vehicle, navigation))
    return spec_table(NODE_SPECS[node]())


on_refresh(_table.cache_clear)


def node_params(node: str, values: dict[str, Any]) -> Params:
    """``values`` read through ``node``'s parameter table (the controller's follows its variant)."""
    variant = str(values.get("variant", "practical")) if node == "controller" else ""
    if variant not in VARIANTS:
        variant = "practical"  # the value is refused with its reason when it is read
    vehicle = values.get("vehicle", "paper") if node == "plant" else "paper"
    if not isinstance(vehicle, str):
        vehicle = "paper"  # likewise
    navigation = values.get("navigation.preset", "perfect") if node == "plant" else "perfect"
    if navigation not in NAV_PRESETS:
        navigation = "perfect"  # likewise
    return Params(node, values, _table(node, variant, vehicle, navigation))


@dataclass
class Scenario:
    """A loaded scenario: per-node flat parameters, with ``/**`` applied to every node."""

    name: str
    source: str
    sections: dict[str, dict[str, Any]]

    @classmethod
    def load(cls, name_or_path: str) -> Scenario:
        """Load a packaged scenario by name (``paper``) or a YAML file by path."""
        path = Path(name_or_path)
        if path.suffix in (".yaml", ".yml") or path.exists():
            if not path.is_file():
                raise ScenarioError(f"scenario file {path} does not exist")
            text, source = path.read_text(), str(path)
        else:
            found = [d / f"{name_or_path}.yaml" for d in config_dirs()]
            found = [f for f in found if f.is_file()]
            if not found:
                raise ScenarioError(
                    f"no scenario named {name_or_path!r}; packaged: {', '.join(list_scenarios())}"
                )
            text, source = found[0].read_text(), str(found[0])
        return cls.from_yaml(text, source)

    @classmethod
    def from_yaml(cls, text: str, source: str = "<string>") -> Scenario:
        """Parse params-file YAML."""
        doc = load_text(text, source) or {}
        if not isinstance(doc, Mapping):
            raise ScenarioError(f"{source}: expected a mapping of node names")
        sections: dict[str, dict[str, Any]] = {}
        for node, body in doc.items():
            # a namespaced graph's params.yaml keys sections by full names (/auv1/plant)
            node = str(node).rsplit("/", 1)[-1] if node != SHARED else SHARED
            if node != SHARED and node not in NODES:
                raise ScenarioError(f"{source}: unknown node {node!r}; expected {NODES} or /**")
            if not isinstance(body, Mapping) or set(body) != {"ros__parameters"}:
                raise ScenarioError(f"{source}: section {node!r} must hold only ros__parameters")
            sections[node] = flatten(body["ros__parameters"] or {})
        name = str(sections.get(SHARED, {}).get("scenario.name", Path(source).stem))
        return cls(name=name, source=source, sections=sections)

    def params(self, node: str) -> Params:
        """The flat parameters one node sees (``/**`` first, its own section on top)."""
        merged = dict(self.sections.get(SHARED, {}))
        merged.update(self.sections.get(node, {}))
        return node_params(node, merged)

    def with_overrides(self, assignments: Iterable[str]) -> Scenario:
        """A copy with ``node.name=value`` assignments applied (``scenario.*`` goes to ``/**``).

        Values are parsed as YAML (``0.5``, ``1e-3``, ``[2, 2]``, ``true``, ``step``:
        :func:`auv_msgs_py.yaml_io.load_value`).
        """
        out = copy.deepcopy(self)
        for item in assignments:
            key, sep, raw = item.partition("=")
            if not sep or "." not in key:
                raise ScenarioError(f"--set expects node.name=value, got {item!r}")
            value = load_value(raw, f"--set {item!r}")
            node, _, name = key.partition(".")
            if node == "scenario":
                node, name = SHARED, key
            elif node not in NODES:
                raise ScenarioError(f"--set {item!r}: unknown node {node!r}; expected {NODES}")
            out.sections.setdefault(node, {})[name] = value
        return out

    def typed(self) -> Scenario:
        """A copy whose values have their parameters' exact types (``40`` becomes ``40.0`` for a
        double), as a params file for the nodes needs: ROS 2 parameter types are strict.
        """
        out = copy.deepcopy(self)
        for node in NODES:
            p = out.params(node)
            for section in (SHARED, node):
                values = out.sections.get(section, {})
                for key, value in values.items():
                    if key in p.specs:
                        values[key] = check_value(p.specs[key], value, node)
        return out

    def to_yaml(self, namespace: str = "") -> str:
        """Params-file YAML of this scenario (flat dotted names, which rcl accepts).

        Under a ``namespace`` the node sections are keyed by the nodes' full names
        (``/auv1/plant``): rcl matches a params-file section against the fully qualified name.
        """
        doc = {
            node if node == SHARED else contract.resolve(node, namespace) if namespace else node: {
                "ros__parameters": dict(values)
            }
            for node, values in self.sections.items()
        }
        return dump_text(doc)

    def shared(self, name: str) -> Any:
        """A ``scenario.*`` parameter (checked, its default when the file does not give it)."""
        return self.params("plant").get(name)

    @property
    def duration(self) -> float:
        """``scenario.duration`` (s)."""
        return float(self.shared("scenario.duration"))

    @property
    def control_period(self) -> float:
        """``scenario.control_period`` (s)."""
        return float(self.shared("scenario.control_period"))

    @property
    def hand_offset(self) -> float:
        """``scenario.hand_offset``: ``l`` of the scored point (m), eq. (8)."""
        return float(self.shared("scenario.hand_offset"))


def share_dirs(sub: str) -> list[Path]:
    """Where the package's data folder ``sub`` (``config``, ``foxglove``) lives, in lookup order.

    ``share/auv_ftc_ros/SUB`` of the install prefix (colcon and pip installs put ``data_files``
    there), then the source tree next to the package (editable installs, a checkout).
    """
    package = Path(__file__).resolve().parents[1]  # the auv_ftc_ros package folder
    candidates = [
        package.parents[3] / "share" / "auv_ftc_ros" / sub,  # <prefix>/lib/pythonX/site-packages
        Path(sys.prefix) / "share" / "auv_ftc_ros" / sub,
        package.parent / sub,  # src/auv_ftc_ros/SUB in a checkout
    ]
    return [d for d in candidates if d.is_dir()]


def config_dirs() -> list[Path]:
    """Where packaged scenarios live, in lookup order (:func:`share_dirs`)."""
    return share_dirs("config")


def list_scenarios() -> list[str]:
    """Names of the packaged scenarios."""
    names = {f.stem for d in config_dirs() for f in d.glob("*.yaml")}
    return sorted(names)


# --- builders -----------------------------------------------------------------------------


def vehicle_record(scenario: Scenario) -> str | None:
    """The vehicle a run simulates, as a vehicle file with its coefficients and scales applied
    (``vehicle.yaml`` beside ``scenario.yaml``, and in the bag's run facts); ``None`` for the
    paper's, whose hull is the scenario's ``plant.mass`` and ``plant.damping``.
    """
    p = scenario.params("plant")
    if p.get("vehicle") == "paper":
        return None
    with refusing("plant"):
        return vehicle_yaml(vehicle_from_params(p))


def envelope_note(scenario: Scenario) -> str | None:
    """A warning when the reference asks more speed than the scenario's vehicle can make at
    full thrust (the paper's 6.28 m/s circle is not for a 2 m/s vehicle), naming the packaged
    scenario made for that vehicle if there is one; ``None`` when it can.
    """
    p = scenario.params("plant")
    if p.get("vehicle") == "paper":
        return None
    with refusing("plant"):
        vehicle = vehicle_from_params(p)
    top, asked = vehicle.top_speed(), build_trajectory(scenario.params("reference")).max_speed
    if top is None or asked <= top:
        return None
    made = f"; --scenario {vehicle.name} is made for it" if vehicle.name in list_scenarios() else ""
    return (
        f"the reference asks up to {asked:.2f} m/s, more than {vehicle.name}'s top speed of "
        f"{top:.2f} m/s (full thrust against its drag): it cannot follow{made} (docs/vehicles.md)"
    )


def build_plant(p: Params) -> PlantSimulator:
    """Plant from ``plant`` parameters (:func:`auv_plant_sim.config.plant_from_params`)."""
    return plant_from_params(p)


def build_trajectory(p: Params) -> Trajectory:
    """Reference trajectory from ``reference`` parameters."""
    kind = p.get("trajectory.type")
    with refusing("reference"):
        shapes = {"circle": Circle, "line": StraightLine, "lemniscate": Lemniscate}
        if kind in shapes:  # each field its parameter trajectory.KIND.NAME
            shape: Trajectory = dataclass_from(p, shapes[kind], f"trajectory.{kind}.")
            return shape
        if kind == "waypoints":
            flat = p.get("trajectory.waypoints.points")
            if len(flat) < 4 or len(flat) % 2:
                raise ValueError("trajectory.waypoints.points must be x0, y0, x1, y1, ...")
            pts = tuple((flat[i], flat[i + 1]) for i in range(0, len(flat), 2))
            return WaypointPath(pts, speed=p.get("trajectory.waypoints.speed"))
    raise ScenarioError(f"reference: unknown trajectory.type {kind!r}")


FAULT_SPEC_FIELDS = tuple(f.name for f in fields(FaultSpec))


def fault_spec(p: Params, channel: str) -> FaultSpec:
    """``fault.<channel>.*`` parameters to a :class:`FaultSpec` (validated)."""
    values = {name: p.get(f"fault.{channel}.{name}") for name in FAULT_SPEC_FIELDS}
    with refusing(f"actuator_channel.fault.{channel}"):
        return FaultSpec(**values)


def build_chain(p: Params) -> ActuatorChain:
    """Actuator chain from ``actuator_channel`` parameters (``saturation`` 0 = unbounded)."""
    kind = p.get("quantizer.type")
    u_min, delta, step = p.get("quantizer.u_min"), p.get("quantizer.delta"), p.get("quantizer.step")
    levels = p.get("quantizer.levels")
    a_r, a_l = p.get("dead_zone.a_right"), p.get("dead_zone.a_left")
    b_r, b_l = p.get("dead_zone.b_right"), p.get("dead_zone.b_left")
    sat = p.get("saturation")
    axes = []
    for i, name in enumerate(CHANNELS):
        fault = ChannelFault(fault_spec(p, name))
        # the vector parameters' element i is channel i: say which one is refused
        with refusing(f"actuator_channel, channel {name} (element [{i}])"):
            axes.append(
                ActuatorAxis(
                    quantizer=make_quantizer(kind, u_min[i], delta[i], levels, step[i]),
                    dead_zone=DeadZone(a_r[i], a_l[i], b_r[i], b_l[i]),
                    tau_max=sat[i] if sat[i] > 0.0 else math.inf,
                    fault=fault,
                )
            )
    return ActuatorChain((axes[0], axes[1]))


def link_spec(p: Params) -> LinkSpec:
    """``link.*`` parameters of the actuator channel to a :class:`LinkSpec` (validated)."""
    burst = {f.name: p.get(f"link.burst.{f.name}") for f in fields(BurstSpec)}
    values = {f.name: p.get(f"link.{f.name}") for f in fields(LinkSpec) if f.name != "burst"}
    with refusing("actuator_channel"):
        return LinkSpec(**values, burst=BurstSpec(**burst))


def build_command_path(p: Params, control_period: float, model_ideal_link: bool) -> CommandPath:
    """The command path from ``actuator_channel`` parameters: link, fail-safe, actuator chain.

    Args:
        p: the actuator channel's parameters.
        control_period: ``Ts`` (s), the link's unit of time.
        model_ideal_link: run the link model even while the link is ideal (the node: a live
            change can make it lossy, and its counts must have run all along); else an ideal
            link is a wire and the model is skipped (``auv-ftc sim``, campaigns).

    """
    safe = p.get("failsafe.tau")
    link = LinkModel(link_spec(p), control_period)
    return CommandPath(build_chain(p), link, (safe[0], safe[1]), not model_ideal_link)


def fault_time(scenario: Scenario) -> float | None:
    """Earliest start of a scheduled fault, ``None`` if healthy: the actuator channel's (eq.
    (10)), a vehicle actuator's (``plant.actuator.NAME.fault.*``) or the navigation's
    (``plant.navigation.Q.fault.*``). A run's ``fault_time_s`` is the earlier of this and the
    first sample a live fault acted on (:func:`auv_ftc_ros.core.metrics.fault_onset`).
    """
    ap, pp = scenario.params("actuator_channel"), scenario.params("plant")
    starts = [spec.start for spec in (fault_spec(ap, ch) for ch in CHANNELS) if spec.enabled]
    vehicle = None if pp.get("vehicle") == "paper" else load_vehicle(str(pp.get("vehicle")))
    plant = plant_fault_onset(pp, vehicle, -math.inf, -math.inf)
    starts += [] if plant is None else [plant]
    return min(starts) if starts else None


def build_controller(p: Params, control_period: float, ref_speed: float = 0.0) -> Controller:
    """Controller from ``controller`` parameters: ``type`` (any installed controller,
    :mod:`auv_ftc_ros.builders.plugins`) and its gains and options.

    ``ref_speed`` (m/s, normalises the NN input) is the parameter of that name when it is > 0,
    else the argument (the offline runner passes the reference's top speed). The keys of the
    other controller types are accepted (and ignored), so one scenario file can carry the gains
    of every controller it is compared with.
    """
    kind = str(p.get("type"))
    with refusing("controller"):
        context = ControllerContext(
            control_period=control_period,
            hand_offset=float(p.get("scenario.hand_offset")),
            ref_speed=float(p.get("ref_speed") or ref_speed),
            nominal=hull_from(p, "nominal."),
        )
        controller: Controller = build_plugin(kind, p, context)
    return controller


def check_known(scenario: Scenario) -> None:
    """Refuse any name no node's table has (typos), naming the closest known one."""
    for node in NODES:
        scenario.params(node).check_unknown(FOREIGN_PARAMETERS)


def check_scenario(scenario: Scenario) -> None:
    """The checks that need more than one parameter, before anything is built or written:
    unknown names, the time base (:func:`auv_msgs_py.params.check_timing`, which the plant node
    runs too). Each part's own conditions are checked when it is built (:func:`build_all`).

    Raises:
        ScenarioError: naming the parameters.

    """
    check_known(scenario)
    check_timing(scenario.duration, scenario.control_period, scenario.params("plant").get("dt"))
