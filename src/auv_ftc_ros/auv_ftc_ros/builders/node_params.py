"""The parameter table of every auv_ftc_ros node (the plant's is ``auv_plant_sim.config``).

One statement of each name, type, range, description and default: the nodes declare their ROS
parameters from these tables, the scenario builders (:mod:`auv_ftc_ros.builders.scenario`) read
scenario files through them, and ``auv-ftc params`` / ``docs/parameters.md`` print them. Defaults
come from the core's dataclasses wherever the core has one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from auv_ftc_ros.core.controllers.fxtnn import (
    VARIANTS,
)
from auv_ftc_ros.core.dead_zone import DeadZone
from auv_ftc_ros.core.faults import FaultSpec
from auv_ftc_ros.core.link import BurstSpec, LinkSpec
from auv_ftc_ros.core.quantizer import QUANTIZER_TYPES, HysteresisQuantizer, UniformQuantizer
from auv_ftc_ros.core.trajectories import (
    TRAJECTORY_TYPES,
    Circle,
    Lemniscate,
    StraightLine,
    WaypointPath,
)
from auv_msgs_py.contract import (
    BAG_SCENE_RATE_HZ,
    CHANNELS,
    DEFAULT_BODY_FRAME,
    DEFAULT_SCENE_RATE_HZ,
    DEFAULT_WORLD_FRAME,
    RECORDED,
)
from auv_msgs_py.hull import hull_specs
from auv_msgs_py.params import (
    RESOLVE_TIMEOUT,
    SCENARIO_SPECS,
    ParamSpec,
    specs_from_fields,
)
from auv_msgs_py.realtime import realtime_specs
from auv_plant_sim.config import plant_specs


def _pair(value: float) -> list[float]:
    return [float(value)] * len(CHANNELS)


def reference_specs() -> list[ParamSpec]:
    """Every parameter of the reference (all structural: read-only)."""
    wp = WaypointPath()
    return [
        *SCENARIO_SPECS,
        ParamSpec("world_frame", DEFAULT_WORLD_FRAME, "frame id of eta_d", read_only=True),
        ParamSpec(
            "trajectory.type",
            "circle",
            " | ".join(TRAJECTORY_TYPES),
            choices=TRAJECTORY_TYPES,
            read_only=True,
        ),
        # each from its field (core/trajectories.py)
        *specs_from_fields(Circle, "trajectory.circle."),
        *specs_from_fields(StraightLine, "trajectory.line."),
        *specs_from_fields(Lemniscate, "trajectory.lemniscate."),
        ParamSpec(
            "trajectory.waypoints.points",
            [float(c) for pt in wp.waypoints for c in pt],
            "x0, y0, x1, y1, ... (m), at least two points",
            variable_length=True,
            read_only=True,
        ),
        *specs_from_fields(WaypointPath, "trajectory.waypoints.", exclude=("waypoints",)),
        *realtime_specs("reference"),
    ]


LINK_QOS = ("reliable", "best_effort")
# the channel applies, and the recorder records as the command, only these publishers' mu; the
# launcher gives the recorder the channel's value (docs/security.md)
MU_SOURCES = ParamSpec(
    "security.mu_sources",
    ["controller"],
    "node names (in the graph's namespace) whose mu is "
    "applied; any other publisher's is dropped and reported (docs/security.md)",
    variable_length=True,
)


def link_specs() -> list[ParamSpec]:
    """The link model's parameters (``link.*``, core/link.py), on the actuator channel."""
    link = specs_from_fields(LinkSpec, "link.", exclude=("burst",))
    burst = specs_from_fields(BurstSpec, "link.burst.")
    return [
        *link,
        *burst,
        ParamSpec(
            "link.qos",
            "reliable",
            "QoS of the mu subscription: reliable (DDS retransmits: loss becomes delay) | "
            "best_effort (DDS loss shows); the model's loss is separate (docs/interfaces.md)",
            read_only=True,
            choices=LINK_QOS,
        ),
        MU_SOURCES,
        RESOLVE_TIMEOUT,
    ]


FAILSAFE_TIMEOUT_S = 0.5  # s of the steady clock without mu before the channel fails safe


def channel_specs() -> list[ParamSpec]:
    """Every parameter of the actuator channel."""
    specs = [
        *SCENARIO_SPECS,
        ParamSpec(
            "quantizer.type", "hysteresis", " | ".join(QUANTIZER_TYPES), choices=QUANTIZER_TYPES
        ),
        # each from its field (core/quantizer.py, core/dead_zone.py): per channel, or shared
        *specs_from_fields(
            HysteresisQuantizer, "quantizer.", exclude=("levels",), per_channel=True
        ),
        *specs_from_fields(HysteresisQuantizer, "quantizer.", exclude=("u_min", "delta")),
        *specs_from_fields(UniformQuantizer, "quantizer.", per_channel=True),
        *specs_from_fields(DeadZone, "dead_zone.", per_channel=True),
        ParamSpec("saturation", _pair(0.0), "|tau_f| limit per channel (N, N m); 0 = none"),
        ParamSpec(
            "failsafe.timeout",
            FAILSAFE_TIMEOUT_S,
            "stale-mu timeout (s, steady clock)",
            lo=0.001,
            hi=60.0,
        ),
        ParamSpec("failsafe.tau", _pair(0.0), "tau applied when mu is stale or non-finite"),
        ParamSpec("body_frame", DEFAULT_BODY_FRAME, "frame id of the wrenches", read_only=True),
        *link_specs(),
        *realtime_specs("actuator_channel"),
    ]
    for ch in CHANNELS:
        specs += specs_from_fields(FaultSpec, f"fault.{ch}.")
    return specs


def controller_specs(variant: str = "practical") -> list[ParamSpec]:
    """Every controller parameter: the common ones, then each installed controller's
    (:mod:`auv_ftc_ros.builders.plugins`: the built-ins and every plug-in); fxtnn's option defaults
    are the preset of ``variant``.
    """
    from auv_ftc_ros.builders.plugins import controller_names, plugin_specs

    names = controller_names()
    specs = [
        *SCENARIO_SPECS,
        # no fixed choices: an unknown or broken name is refused by the registry, with what is
        # installed or the plug-in's import error (plugins.find_plugin)
        ParamSpec(
            "type",
            "fxtnn",
            "the controller, one of the installed: " + " | ".join(names),
            read_only=True,
        ),
        ParamSpec(
            "variant",
            "practical",
            "fxtnn variant: " + " | ".join(VARIANTS),
            choices=VARIANTS,
            read_only=True,
        ),
        ParamSpec(
            "ref_speed",
            0.0,
            "reference top speed V normalising the NN input (m/s); 0: from "
            "the reference (offline only)",
            lo=0.0,
            read_only=True,
        ),
        ParamSpec("body_frame", DEFAULT_BODY_FRAME, "frame id of mu", read_only=True),
        RESOLVE_TIMEOUT,
        # what the law is told of the hull (ControllerContext.nominal), apart from the plant's
        *hull_specs("nominal.", "the hull the controller is told: "),
        *realtime_specs("controller"),
    ]
    for name in names:
        specs += plugin_specs(name, variant)
    return specs


def recorder_specs() -> list[ParamSpec]:
    """The recorder's parameters."""
    return [
        ParamSpec("output", "bag", "bag directory to create (must not exist)", read_only=True),
        ParamSpec(
            "topics",
            [t.name for t in RECORDED],
            "topics to record (contract names)",
            read_only=True,
        ),
        MU_SOURCES,
        RESOLVE_TIMEOUT,
        *foxglove_specs("foxglove."),
        ParamSpec(
            "scene.rate",
            BAG_SCENE_RATE_HZ,
            "3D scene frames (/tf, auv/scene/markers) per simulated second written into the "
            "bag when it closes; 0: none",
            read_only=True,
            lo=0.0,
            hi=100.0,
        ),
    ]


def foxglove_specs(prefix: str = "") -> list[ParamSpec]:
    """The live view's parameters: the foxglove node's, and the recorder's under ``foxglove.``
    (``auv-ftc sil --foxglove`` serves the view from the recorder, which reads every topic
    anyway).
    """
    specs = [
        ParamSpec(
            "host",
            "127.0.0.1",
            "address the WebSocket server binds (another address exposes the graph: your choice)",
            read_only=True,
        ),
        ParamSpec("port", 8765, "TCP port; 0 picks a free one", read_only=True, lo=0, hi=65535),
        ParamSpec(
            "scene.rate",
            DEFAULT_SCENE_RATE_HZ,
            "3D scene frames per wall second",
            read_only=True,
            lo=0.1,
            hi=120.0,
        ),
        ParamSpec(
            "relay.rate",
            100.0,
            "reads of the watched topics per wall second (a per-sample topic: its newest sample)",
            read_only=True,
            lo=1.0,
            hi=1000.0,
        ),
        ParamSpec(
            "backlog",
            1024,
            "messages queued per client before its oldest are dropped",
            read_only=True,
            lo=16,
            hi=1_000_000,
        ),
    ]
    if not prefix:
        return specs
    return [
        ParamSpec(f"{prefix}enabled", False, "serve the live view from this node", read_only=True),
        *(replace(s, name=prefix + s.name) for s in specs),
    ]


# every node of the graph and its table (the controller's depends on the variant)
NODE_SPECS: dict[str, Callable[[], list[ParamSpec]]] = {
    "plant": plant_specs,
    "reference": reference_specs,
    "actuator_channel": channel_specs,
    "controller": controller_specs,
}
