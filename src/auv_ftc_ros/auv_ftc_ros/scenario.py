"""Scenario files (ROS 2 params-file YAML) and the builders that turn parameters into core objects.

A scenario file has one section per node, ``node_name: ros__parameters: {...}``, plus ``/**`` for
parameters every node shares (``scenario.duration`` and friends). Nested mappings flatten to
dotted names exactly as rcl does, so the same file configures ``auv-ftc sim`` and the ROS nodes
(``--ros-args --params-file``). Every builder consumes its keys through :class:`Params`, which
refuses unknown names (typos) with a suggestion instead of silently ignoring them.
"""

from __future__ import annotations

import copy
import difflib
import math
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from auv_ftc_ros.core.actuator_chain import ActuatorChain, ActuatorChannel
from auv_ftc_ros.core.controllers.base import Controller
from auv_ftc_ros.core.controllers.baseline import BaselineController, BaselineGains
from auv_ftc_ros.core.controllers.fxtnn import (
    FxtnnController,
    FxtnnGains,
    FxtnnOptions,
    options_for,
)
from auv_ftc_ros.core.controllers.open_loop import OpenLoopController
from auv_ftc_ros.core.dead_zone import DeadZone
from auv_ftc_ros.core.faults import ChannelFault, FaultSpec
from auv_ftc_ros.core.quantizer import make_quantizer
from auv_ftc_ros.core.trajectories import Circle, Lemniscate, StraightLine, Trajectory, WaypointPath
from auv_plant_sim.config import plant_from_params
from auv_plant_sim.simulator import PlantSimulator

NODES = ("plant", "reference", "actuator_channel", "controller")
SHARED = "/**"
CONTROLLERS = ("fxtnn", "baseline", "open_loop")
# the comparison controller runs with a static quantizer (docs/controller.md, baseline)
CONTROLLER_PRESETS: dict[str, dict[str, Any]] = {
    "baseline": {"actuator_channel.quantizer.type": "logarithmic"},
}


class ScenarioError(ValueError):
    """A scenario file or override that cannot be used; the message says which and why."""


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


@dataclass
class Params:
    """One node's flat parameters; records which keys were read.

    Args:
        node: node name (for messages).
        values: flat ``name -> value``.

    """

    node: str
    values: dict[str, Any]
    used: set[str] = field(default_factory=set)

    def get(self, key: str, default: Any) -> Any:
        """The value of ``key``, or ``default``; type-checked against the default's type."""
        self.used.add(key)
        if key not in self.values:
            return default
        value = self.values[key]
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise ScenarioError(f"{self.node}.{key} must be true or false, got {value!r}")
        elif isinstance(default, float | int) and not isinstance(default, bool):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ScenarioError(f"{self.node}.{key} must be a number, got {value!r}")
            if isinstance(default, int) and not isinstance(value, int):
                raise ScenarioError(f"{self.node}.{key} must be an integer, got {value!r}")
            if isinstance(default, float):
                value = float(value)
                if not math.isfinite(value):
                    raise ScenarioError(f"{self.node}.{key} must be finite, got {value!r}")
        elif isinstance(default, list | tuple):
            if not isinstance(value, list | tuple) or (len(value) != len(default) and default):
                raise ScenarioError(
                    f"{self.node}.{key} must be a list of {len(default)} numbers, got {value!r}"
                )
            if any(isinstance(v, bool) or not isinstance(v, int | float) for v in value):
                raise ScenarioError(f"{self.node}.{key} must hold numbers only, got {value!r}")
            value = [float(v) for v in value]
            if not all(math.isfinite(v) for v in value):
                raise ScenarioError(f"{self.node}.{key} must be finite, got {value!r}")
        elif isinstance(default, str) and not isinstance(value, str):
            raise ScenarioError(f"{self.node}.{key} must be a string, got {value!r}")
        return value

    def check_unused(self, ignore: Iterable[str] = ()) -> None:
        """Refuse keys nobody read (typos), suggesting the closest known name."""
        unknown = sorted(set(self.values) - self.used - set(ignore))
        if not unknown:
            return
        hints = []
        for key in unknown:
            close = difflib.get_close_matches(key, sorted(self.used), n=1)
            hints.append(f"{key}" + (f" (did you mean {close[0]}?)" if close else ""))
        raise ScenarioError(f"unknown parameter(s) for {self.node}: {', '.join(hints)}")


# parameters rclpy declares on every node, and the scenario keys every node may see
COMMON_KEYS = ("use_sim_time", "scenario.name", "scenario.duration", "scenario.control_period")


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
        try:
            doc = yaml.safe_load(text) or {}
        except yaml.YAMLError as exc:
            raise ScenarioError(f"{source}: not valid YAML: {exc}") from None
        if not isinstance(doc, Mapping):
            raise ScenarioError(f"{source}: expected a mapping of node names")
        sections: dict[str, dict[str, Any]] = {}
        for node, body in doc.items():
            node = str(node).lstrip("/") if node != SHARED else SHARED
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
        return Params(node, merged)

    def with_overrides(self, assignments: Iterable[str]) -> Scenario:
        """A copy with ``node.name=value`` assignments applied (``scenario.*`` goes to ``/**``).

        Values are parsed as YAML (``0.5``, ``[2, 2]``, ``true``, ``step``).
        """
        out = copy.deepcopy(self)
        for item in assignments:
            key, sep, raw = item.partition("=")
            if not sep or "." not in key:
                raise ScenarioError(f"--set expects node.name=value, got {item!r}")
            try:
                value = yaml.safe_load(raw) if raw.strip() else ""
            except yaml.YAMLError as exc:
                raise ScenarioError(f"--set {item!r}: value is not valid YAML: {exc}") from None
            node, _, name = key.partition(".")
            if node == "scenario":
                node, name = SHARED, key
            elif node not in NODES:
                raise ScenarioError(f"--set {item!r}: unknown node {node!r}; expected {NODES}")
            out.sections.setdefault(node, {})[name] = value
        return out

    def to_yaml(self) -> str:
        """Params-file YAML of this scenario (flat dotted names, which rcl accepts)."""
        doc = {node: {"ros__parameters": dict(values)} for node, values in self.sections.items()}
        return yaml.safe_dump(doc, sort_keys=False)

    @property
    def duration(self) -> float:
        """``scenario.duration`` (s)."""
        return float(self.sections.get(SHARED, {}).get("scenario.duration", 200.0))

    @property
    def control_period(self) -> float:
        """``scenario.control_period`` (s)."""
        return float(self.sections.get(SHARED, {}).get("scenario.control_period", 0.01))


def config_dirs() -> list[Path]:
    """Where packaged scenarios live, in lookup order.

    ``share/auv_ftc_ros/config`` of the install prefix (colcon and pip installs put ``data_files``
    there), then the source tree next to the package (editable installs, a checkout).
    """
    here = Path(__file__).resolve().parent
    candidates = [
        here.parents[3] / "share" / "auv_ftc_ros" / "config",  # <prefix>/lib/pythonX/site-packages
        Path(sys.prefix) / "share" / "auv_ftc_ros" / "config",
        here.parent / "config",  # src/auv_ftc_ros/config in a checkout
    ]
    return [d for d in candidates if d.is_dir()]


def list_scenarios() -> list[str]:
    """Names of the packaged scenarios."""
    names = {f.stem for d in config_dirs() for f in d.glob("*.yaml")}
    return sorted(names)


# --- builders -----------------------------------------------------------------------------


def build_plant(p: Params) -> PlantSimulator:
    """Plant from ``plant`` parameters (:func:`auv_plant_sim.config.plant_from_params`)."""
    try:
        return plant_from_params(p.get)
    except ValueError as exc:
        raise ScenarioError(f"plant: {exc}") from None


def build_trajectory(p: Params) -> Trajectory:
    """Reference trajectory from ``reference`` parameters."""
    kind = p.get("trajectory.type", "circle")
    try:
        if kind == "circle":
            c = p.get("trajectory.circle.center", [0.0, 0.0])
            return Circle(
                radius=p.get("trajectory.circle.radius", 100.0),
                omega=p.get("trajectory.circle.omega", 0.02 * math.pi),
                center=(c[0], c[1]),
                phase=p.get("trajectory.circle.phase", 0.0),
            )
        if kind == "line":
            s = p.get("trajectory.line.start", [0.0, 0.0])
            return StraightLine(
                start=(s[0], s[1]),
                heading=p.get("trajectory.line.heading", 0.0),
                speed=p.get("trajectory.line.speed", 2.0),
            )
        if kind == "lemniscate":
            c = p.get("trajectory.lemniscate.center", [0.0, 0.0])
            return Lemniscate(
                a=p.get("trajectory.lemniscate.a", 100.0),
                b=p.get("trajectory.lemniscate.b", 60.0),
                omega=p.get("trajectory.lemniscate.omega", 0.02 * math.pi),
                center=(c[0], c[1]),
            )
        if kind == "waypoints":
            flat = p.get("trajectory.waypoints.points", [])
            if len(flat) < 4 or len(flat) % 2:
                raise ValueError("trajectory.waypoints.points must be x0, y0, x1, y1, ...")
            pts = tuple((flat[i], flat[i + 1]) for i in range(0, len(flat), 2))
            return WaypointPath(pts, speed=p.get("trajectory.waypoints.speed", 2.0))
    except ValueError as exc:
        raise ScenarioError(f"reference: {exc}") from None
    raise ScenarioError(f"reference: unknown trajectory.type {kind!r}")


FAULT_FIELDS = tuple(f.name for f in fields(FaultSpec))


def fault_spec(p: Params, channel: str) -> FaultSpec:
    """``fault.<channel>.*`` parameters to a :class:`FaultSpec` (validated)."""
    base = FaultSpec()
    values = {name: p.get(f"fault.{channel}.{name}", getattr(base, name)) for name in FAULT_FIELDS}
    try:
        return FaultSpec(**values)
    except ValueError as exc:
        raise ScenarioError(f"actuator_channel: fault.{channel}: {exc}") from None


def build_chain(p: Params) -> ActuatorChain:
    """Actuator chain from ``actuator_channel`` parameters (``saturation`` 0 = unbounded)."""
    kind = p.get("quantizer.type", "hysteresis")
    u_min = p.get("quantizer.u_min", [5.0, 5.0])
    delta = p.get("quantizer.delta", [0.2, 0.2])
    step = p.get("quantizer.step", [5.0, 5.0])
    levels = p.get("quantizer.levels", 50)
    a_r = p.get("dead_zone.a_right", [1.2, 1.2])
    a_l = p.get("dead_zone.a_left", [1.2, 1.2])
    b_r = p.get("dead_zone.b_right", [10.0, 10.0])
    b_l = p.get("dead_zone.b_left", [-5.0, -5.0])
    sat = p.get("saturation", [0.0, 0.0])
    channels = []
    try:
        for i, name in enumerate(("u", "r")):
            channels.append(
                ActuatorChannel(
                    quantizer=make_quantizer(kind, u_min[i], delta[i], levels, step[i]),
                    dead_zone=DeadZone(a_r[i], a_l[i], b_r[i], b_l[i]),
                    tau_max=sat[i] if sat[i] > 0.0 else math.inf,
                    fault=ChannelFault(fault_spec(p, name)),
                )
            )
    except ValueError as exc:
        raise ScenarioError(f"actuator_channel: {exc}") from None
    return ActuatorChain((channels[0], channels[1]))


def fault_time(p: Params) -> float | None:
    """Earliest start of an enabled fault (the metrics' fault time), ``None`` if healthy."""
    specs = [fault_spec(p, ch) for ch in ("u", "r")]
    starts = [spec.start for spec in specs if spec.enabled]
    return min(starts) if starts else None


def _gains(p: Params, cls: type, prefix: str = "") -> Any:
    base = cls()
    values = {}
    for f in fields(cls):
        default = getattr(base, f.name)
        value = p.get(prefix + f.name, list(default) if isinstance(default, tuple) else default)
        values[f.name] = tuple(value) if isinstance(value, list) else value
    return cls(**values)


def controller_keys() -> set[str]:
    """Every parameter name of every controller type (a scenario may carry them all)."""
    keys = {"type", "variant", "ref_speed", "open_loop.tau_u", "open_loop.tau_r"}
    keys.update(f.name for f in fields(FxtnnGains))
    keys.update("options." + f.name for f in fields(FxtnnOptions))
    keys.update("baseline." + f.name for f in fields(BaselineGains))
    return keys


def hand_offset(p: Params) -> float:
    """The hand-position offset ``l`` of eq. (8) the scenario's metrics use."""
    kind = p.values.get("type", "fxtnn")
    return float(p.values.get("baseline.l" if kind == "baseline" else "l", FxtnnGains().l))


def build_controller(p: Params, control_period: float, ref_speed: float = 0.0) -> Controller:
    """Controller from ``controller`` parameters: ``type`` and its gains and options.

    ``ref_speed`` (m/s, normalises the NN input) is the parameter of that name when it is > 0,
    else the argument (the offline runner passes the reference's top speed). The keys of the
    other controller types are accepted (and ignored), so one scenario file can carry the gains
    of every controller it is compared with.
    """
    kind = p.get("type", "fxtnn")
    ref_speed = p.get("ref_speed", 0.0) or ref_speed
    if not ref_speed > 0.0 and kind != "open_loop":
        raise ScenarioError("controller: ref_speed (the reference's top speed, m/s) must be > 0")
    p.used.update(controller_keys())
    try:
        if kind == "fxtnn":
            variant = p.get("variant", "practical")
            preset = options_for(variant)
            opts = {}
            for f in fields(FxtnnOptions):
                default = getattr(preset, f.name)
                value = p.get(
                    "options." + f.name, list(default) if isinstance(default, tuple) else default
                )
                opts[f.name] = tuple(value) if isinstance(value, list) else value
            return FxtnnController(
                _gains(p, FxtnnGains), FxtnnOptions(**opts), control_period, ref_speed
            )
        if kind == "baseline":
            return BaselineController(
                _gains(p, BaselineGains, "baseline."), control_period, ref_speed
            )
        if kind == "open_loop":
            return OpenLoopController(p.get("open_loop.tau_u", 0.0), p.get("open_loop.tau_r", 0.0))
    except ValueError as exc:
        raise ScenarioError(f"controller: {exc}") from None
    raise ScenarioError(f"controller: unknown type {kind!r}; expected one of {CONTROLLERS}")
