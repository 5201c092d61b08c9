"""The 3D scene of a run in standard ROS 2 types: ``tf2_msgs/TFMessage`` (``odom -> base_link``,
REP-105) and ``visualization_msgs/MarkerArray`` (hull, heading, reference, trails, thrust arrows),
serialized to CDR with ``rosbags`` (``tf2_msgs`` has no Python wheel; no rclpy needed), so the
same bytes go into a bag (``auv-ftc sil``, ``auv-ftc sim --bag``) and to a Foxglove client.

Markers, all in the world frame (``frame_id`` = ``world_frame``), namespace ``auv_ftc``:

- hull (id 0, a 2 x 0.6 x 0.4 m box at the vehicle's pose), coloured by the fault state:
  green healthy, orange a fault active, red the fail-safe applied;
- heading (id 1, an arrow 3 m along the bow);
- reference point (id 2, a sphere at eta_d);
- thrust (ids 3-6): applied ``tau_u`` (solid) against commanded ``mu_u`` (pale) along the bow,
  1 m per 200 N; ``tau_r`` against ``mu_r`` across the bow, 1 m per 100 N m;
- trails: the vehicle's and the reference's travelled paths, one ``LINE_STRIP`` per
  :data:`TRAIL_SEGMENT_S` of simulated time (ids from 100 up), each sent while it grows and kept
  by the viewer afterwards, so a frame stays small however long the run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np

from auv_ftc_ros.builders.recording.bag import jazzy_typestore
from auv_msgs_py import cdr, contract
from auv_msgs_py.contract import (
    DEFAULT_BODY_FRAME,
    DEFAULT_WORLD_FRAME,
    SCENE_MARKERS,
    SCENE_TF,
)

FORCE_SCALE_M_PER_N = 1.0 / 200.0
MOMENT_SCALE_M_PER_NM = 1.0 / 100.0
TRAIL_SEGMENT_S = 2.0
HEALTHY, FAULT, FAILSAFE = (0.1, 0.7, 0.2, 1.0), (1.0, 0.55, 0.0, 1.0), (0.85, 0.1, 0.1, 1.0)


def ros2msg_schema(type_name: str) -> str:
    """The ``ros2msg`` schema text of a type (its definition and its dependencies'), as
    Foxglove and MCAP expect it.
    """
    return str(jazzy_typestore().generate_msgdef(type_name, ros_version=2)[0])


def _default(type_name: str, **values: Any) -> Any:
    """A message of ``type_name`` with every field zero / empty, ``values`` on top."""
    return jazzy_typestore().types[type_name](**{**_zero_fields(type_name), **values})


@cache
def _zero_fields(type_name: str) -> dict[str, Any]:
    """Zero / empty values of a type's fields (built once; shared, only ever serialized)."""
    from rosbags.interfaces import Nodetype

    out: dict[str, Any] = {}
    for name, (kind, detail) in jazzy_typestore().fielddefs[type_name][1]:
        if kind == Nodetype.BASE:
            base = detail[0]
            out[name] = "" if base == "string" else False if base == "bool" else 0
        elif kind == Nodetype.NAME:
            out[name] = _default(detail)
        else:
            elem = detail[0]
            if elem[0] == Nodetype.BASE and elem[1][0] != "string":
                out[name] = np.zeros(detail[1] if kind == Nodetype.ARRAY else 0, dtype=elem[1][0])
            else:
                out[name] = (
                    []
                    if kind == Nodetype.SEQUENCE
                    else [_default(elem[1]) for _ in range(detail[1])]
                )
    return out


def _time(ns: int) -> Any:
    return _default(
        "builtin_interfaces/msg/Time", sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
    )


def _quat(yaw: float) -> Any:
    return _default("geometry_msgs/msg/Quaternion", z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def _point(x: float, y: float, z: float = 0.0) -> Any:
    return _default("geometry_msgs/msg/Point", x=x, y=y, z=z)


@dataclass
class SceneState:
    """What one frame shows (the run's signals at one stamp)."""

    t_ns: int
    x: float
    y: float
    psi: float
    x_d: float
    y_d: float
    tau: tuple[float, float] = (0.0, 0.0)
    mu: tuple[float, float] = (0.0, 0.0)
    fault_active: bool = False
    failsafe: bool = False
    log_ns: int = -1  # the bag's log time of the frame (-1: the stamp, as sim --bag logs)


@dataclass
class SceneBuilder:
    """Frames of the scene (CDR bytes per topic); keeps the trails between frames."""

    world_frame: str = DEFAULT_WORLD_FRAME
    body_frame: str = DEFAULT_BODY_FRAME
    _trail: list[tuple[float, float]] = field(default_factory=list)
    _ref_trail: list[tuple[float, float]] = field(default_factory=list)
    _segment: int = -1

    def frame(self, s: SceneState) -> dict[str, bytes]:
        """``{tf topic: TFMessage CDR, markers topic: MarkerArray CDR}`` for one stamp."""
        ts = jazzy_typestore()
        stamp = _time(s.t_ns)
        header = _default("std_msgs/msg/Header", stamp=stamp, frame_id=self.world_frame)
        tf = _default(
            "geometry_msgs/msg/TransformStamped",
            header=header,
            child_frame_id=self.body_frame,
            transform=_default(
                "geometry_msgs/msg/Transform",
                translation=_default("geometry_msgs/msg/Vector3", x=s.x, y=s.y),
                rotation=_quat(s.psi),
            ),
        )
        tf_msg = _default("tf2_msgs/msg/TFMessage", transforms=[tf])
        segment = int(s.t_ns // int(TRAIL_SEGMENT_S * 1e9))
        if segment != self._segment:  # a new segment starts where the last one ended
            self._trail, self._ref_trail = self._trail[-1:], self._ref_trail[-1:]
            self._segment = segment
        self._trail.append((s.x, s.y))
        self._ref_trail.append((s.x_d, s.y_d))
        color = FAILSAFE if s.failsafe else FAULT if s.fault_active else HEALTHY
        cos_psi, sin_psi = math.cos(s.psi), math.sin(s.psi)
        markers = [
            self._marker(header, 0, 1, _pose(s.x, s.y, s.psi), (2.0, 0.6, 0.4), color),
            self._marker(header, 1, 0, _pose(s.x, s.y, s.psi), (3.0, 0.15, 0.15), (0, 0, 0, 0.8)),
            self._marker(header, 2, 2, _pose(s.x_d, s.y_d, 0.0), (0.6, 0.6, 0.6), (0, 0, 0, 1)),
            self._arrow(
                header,
                3,
                s.x,
                s.y,
                cos_psi,
                sin_psi,
                s.tau[0] * FORCE_SCALE_M_PER_N,
                (0.1, 0.3, 0.9, 1.0),
            ),
            self._arrow(
                header,
                4,
                s.x,
                s.y,
                cos_psi,
                sin_psi,
                s.mu[0] * FORCE_SCALE_M_PER_N,
                (0.1, 0.3, 0.9, 0.35),
            ),
            self._arrow(
                header,
                5,
                s.x + cos_psi,
                s.y + sin_psi,
                -sin_psi,
                cos_psi,
                s.tau[1] * MOMENT_SCALE_M_PER_NM,
                (0.6, 0.1, 0.7, 1.0),
            ),
            self._arrow(
                header,
                6,
                s.x + cos_psi,
                s.y + sin_psi,
                -sin_psi,
                cos_psi,
                s.mu[1] * MOMENT_SCALE_M_PER_NM,
                (0.6, 0.1, 0.7, 0.35),
            ),
            self._strip(header, 100 + 2 * segment, self._trail, (0.12, 0.47, 0.71, 1.0)),
            self._strip(header, 101 + 2 * segment, self._ref_trail, (0.2, 0.2, 0.2, 0.6)),
        ]
        array = _default("visualization_msgs/msg/MarkerArray", markers=markers)
        return {
            SCENE_TF.name: bytes(ts.serialize_cdr(tf_msg, "tf2_msgs/msg/TFMessage")),
            SCENE_MARKERS.name: bytes(
                ts.serialize_cdr(array, "visualization_msgs/msg/MarkerArray")
            ),
        }

    @staticmethod
    def _marker(
        header: Any,
        mid: int,
        kind: int,
        pose: Any,
        scale: tuple[float, float, float],
        rgba: tuple[float, ...],
        points: list[Any] | None = None,
    ) -> Any:
        return _default(
            "visualization_msgs/msg/Marker",
            header=header,
            ns="auv_ftc",
            id=mid,
            type=kind,
            action=0,
            pose=pose,
            scale=_default("geometry_msgs/msg/Vector3", x=scale[0], y=scale[1], z=scale[2]),
            color=_default("std_msgs/msg/ColorRGBA", r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
            points=points or [],
        )

    def _arrow(
        self,
        header: Any,
        mid: int,
        x: float,
        y: float,
        dx: float,
        dy: float,
        length: float,
        rgba: tuple[float, ...],
    ) -> Any:
        # ARROW with two points: from the hull along (dx, dy), signed length
        pts = [_point(x, y, 0.3), _point(x + dx * length, y + dy * length, 0.3)]
        return self._marker(header, mid, 0, _pose(0.0, 0.0, 0.0), (0.12, 0.25, 0.3), rgba, pts)

    def _strip(
        self, header: Any, mid: int, pts: list[tuple[float, float]], rgba: tuple[float, ...]
    ) -> Any:
        points = [_point(px, py) for px, py in pts]
        return self._marker(header, mid, 4, _pose(0.0, 0.0, 0.0), (0.15, 0.0, 0.0), rgba, points)


def _pose(x: float, y: float, yaw: float) -> Any:
    return _default("geometry_msgs/msg/Pose", position=_point(x, y), orientation=_quat(yaw))


def scene_every(control_period: float, rate_hz: float) -> int:
    """Samples between scene frames in a bag (simulated time: the bag replays at that rate)."""
    return max(1, round(1.0 / (rate_hz * control_period)))


def fault_active(gamma_u: float, gamma_r: float, chi_u: float, chi_r: float) -> bool:
    """A fault acts (eq. (10)): lost effectiveness or a bias on either channel."""
    return gamma_u < 1.0 or gamma_r < 1.0 or chi_u != 0.0 or chi_r != 0.0


def state_from_series(series: Mapping[str, Any], k: int) -> SceneState:
    """Sample ``k`` of a run record (``timeseries.npz`` keys) as a scene state (the record has
    no fail-safe flag: an offline run's link fail-safe shows as its applied ``tau``).
    """
    active = fault_active(*(float(series[f][k]) for f in ("gamma_u", "gamma_r", "chi_u", "chi_r")))
    return SceneState(
        t_ns=round(float(series["t"][k]) * 1e9),
        x=float(series["x"][k]),
        y=float(series["y"][k]),
        psi=float(series["psi"][k]),
        x_d=float(series["x_d"][k]),
        y_d=float(series["y_d"][k]),
        tau=(float(series["tau_u"][k]), float(series["tau_r"][k])),
        mu=(float(series["mu_u"][k]), float(series["mu_r"][k])),
        fault_active=active,
    )


# the per-sample topics a scene frame is made of
SCENE_INPUTS = (
    contract.ODOMETRY,
    contract.REFERENCE,
    contract.TAU,
    contract.MU,
    contract.FAULT_TRUTH,
)


class SceneTracker:
    """Scene states from the graph's raw per-sample messages (the recorder, the foxglove node).

    Args:
        every_ns: keep the state of every stamp that is a multiple of this (a bag's scene
            frames, written when it closes); ``0`` keeps only the newest (a live view).

    """

    # stamps in flight. A sample's messages do not arrive together: the reference runs ahead
    # of a pinned reader's odometry, by tens of frames across containers (docker/compose.yaml)
    KEEP = 64

    def __init__(self, every_ns: int = 0) -> None:
        self.every_ns = every_ns
        self._partial: dict[int, dict[str, Any]] = {}
        self.kept: list[SceneState] = []
        self.newest: SceneState | None = None

    def feed(self, topic: str, data: bytes, log_ns: int = -1) -> None:
        """One raw message of contract topic ``topic`` (relative name), received at ``log_ns``
        (the bag's log time of the scene frame when the message is the sample's odometry).
        """
        if topic == contract.FAULT_TRUTH.name:
            v = cdr.unpack_labelled(data)
            ns = round(v["stamp_s"] * 1e9)
            if self._wanted(ns):
                self._part(ns)["fault"] = v
            return
        ns = cdr.header_stamp(data)
        if not self._wanted(ns):
            return
        part = self._part(ns)
        if topic == contract.ODOMETRY.name:
            part["pose"] = cdr.unpack_odometry(data)[1][:3]
            part["log_ns"] = log_ns
            self._complete(ns)
        elif topic == contract.REFERENCE.name:
            part["ref"] = cdr.unpack_reference(data)[1]
        elif topic in (contract.TAU.name, contract.MU.name):
            w = cdr.unpack_wrench(data)[1]
            part[topic] = (w[0], w[5])

    def _wanted(self, ns: int) -> bool:
        return self.every_ns == 0 or ns % self.every_ns == 0

    def _part(self, ns: int) -> dict[str, Any]:
        if self.every_ns == 0:  # a live view: the newest of each input, whatever its stamp
            return self._partial.setdefault(0, {})
        part = self._partial.get(ns)
        if part is None:
            part = self._partial[ns] = {}
            # the oldest go, never the stamp asked for (a late one is kept until the next)
            for old in [s for s in sorted(self._partial)[: -self.KEEP] if s != ns]:
                self._finish(old)
        return part

    def _complete(self, ns: int) -> None:
        # odometry of sample k comes after the sample's tau: the newest full state is k
        part = self._partial[0 if self.every_ns == 0 else ns]
        if "pose" in part:
            self.newest = _state(ns, part)

    def _finish(self, ns: int) -> None:
        part = self._partial.pop(ns)
        if "pose" in part and self.every_ns:
            self.kept.append(_state(ns, part))

    def close(self) -> list[SceneState]:
        """Every kept state, in stamp order (the ones still in flight included)."""
        for ns in sorted(self._partial):
            self._finish(ns)
        return sorted(self.kept, key=lambda s: s.t_ns)


def _state(ns: int, part: dict[str, Any]) -> SceneState:
    x, y, psi = part["pose"]
    x_d, y_d = part.get("ref", (x, y))
    fault = part.get("fault", {})
    active = fault_active(
        fault.get("gamma_u", 1.0),
        fault.get("gamma_r", 1.0),
        fault.get("chi_u", 0.0),
        fault.get("chi_r", 0.0),
    )
    tau, mu = part.get(contract.TAU.name, (0.0, 0.0)), part.get(contract.MU.name, (0.0, 0.0))
    return SceneState(
        ns,
        x,
        y,
        psi,
        x_d,
        y_d,
        tau,
        mu,
        active,
        bool(fault.get("safe", 0.0)),
        part.get("log_ns", -1),
    )


def write_scene(
    bag: Any,
    states: list[SceneState],
    namespace: str = "",
    world_frame: str = DEFAULT_WORLD_FRAME,
    body_frame: str = DEFAULT_BODY_FRAME,
) -> int:
    """Write the scene frames of ``states`` into a
    :class:`~auv_ftc_ros.builders.recording.bag.BagWriter` (topics resolved in ``namespace``);
    returns the number of frames.
    """
    builder = SceneBuilder(world_frame, body_frame)
    names = {t.name: contract.resolve(t.name, namespace) for t in (SCENE_TF, SCENE_MARKERS)}
    for t in (SCENE_TF, SCENE_MARKERS):
        bag.add_topic(names[t.name], t.type_name)
    for st in states:
        for topic, data in builder.frame(st).items():
            bag.write(names[topic], st.log_ns if st.log_ns >= 0 else st.t_ns, data)
    return len(states)
