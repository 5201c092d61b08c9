"""The contract of the auv-ftc node graph: node names, topics (names, types, QoS, who publishes,
who listens), label layouts and the run record's signal names.

Every node, the recorder, the offline bag writer, the analysis and the launcher take these facts
from here, and ``docs/interfaces.md`` documents the same table. The module is plain Python (no
rclpy): message types are named (``nav_msgs/msg/Odometry``) and QoS is described by
:class:`QosSpec`; :mod:`auv_msgs_py.node_tools` turns both into rclpy objects. Standard
``common_interfaces`` messages only. Frames follow REP-103/105: an ENU world frame (``odom``) and a
FLU body frame (``base_link``); the paper's ``(x, y, psi, u, v, r)`` have the same kinematics in
NED/FRD and ENU/FLU (errata), so they are published as they are.

Topic names are relative (``auv/odometry``), so the default graph publishes ``/auv/odometry`` and
a graph started under a namespace ``/auv1`` publishes ``/auv1/auv/odometry``. The simulated clock
is the one absolute name (rclpy's time source subscribes ``/clock``); a namespaced graph remaps it
to ``/NAMESPACE/clock`` (:func:`clock_remap`), so one vehicle's plant never clocks another's nodes.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

from auv_msgs_py.state import STATE_NAMES

CHANNELS = ("u", "r")  # the actuated channels: surge force tau_u, yaw moment tau_r
NODES = ("plant", "reference", "actuator_channel", "controller")
RECORDER = "recorder"
FOXGLOVE = "foxglove"  # the live view's server (optional: auv-ftc sil --foxglove)
SUPERVISOR = "sil_supervisor"  # the launcher's own node


@dataclass(frozen=True)
class QosSpec:
    """A QoS profile as plain data: keep-last ``depth``, reliable or best effort, volatile or
    transient local.
    """

    reliable: bool = True
    depth: int = 1000
    transient_local: bool = False


# Reliable, volatile, deep enough that a lock-step burst or a slow subscriber never drops a sample.
DATA_QOS = QosSpec(reliable=True, depth=1000)
# rclpy's time source subscribes /clock best effort, depth 1; a reliable writer matches it.
CLOCK_QOS = QosSpec(reliable=True, depth=10)


@dataclass(frozen=True)
class Topic:
    """One topic of the contract.

    Attributes:
        name: relative to the graph's namespace (``/clock`` is absolute, see the module docstring).
        type_name: the ROS 2 type, ``package/msg/Name``.
        qos: the QoS every publisher and subscriber of the graph uses.
        publisher: the node that publishes it (``all``: every node).
        subscribers: the nodes of the graph that subscribe (the recorder subscribes to all).
        description: what the message carries.

    """

    name: str
    type_name: str
    qos: QosSpec
    publisher: str
    subscribers: tuple[str, ...]
    description: str


CLOCK = Topic(
    "/clock",
    "rosgraph_msgs/msg/Clock",
    CLOCK_QOS,
    "plant",
    ("reference", "actuator_channel"),
    "simulated time (a node of yours reads it with use_sim_time, which the params file sets)",
)
ODOMETRY = Topic(
    "auv/odometry",
    "nav_msgs/msg/Odometry",
    DATA_QOS,
    "plant",
    ("controller",),
    "the state at the stamp as the navigation delivers it (the truth with navigation preset "
    "perfect): pose x, y (m), yaw psi (quaternion); body twist u, v (m/s), r (rad/s)",
)
# What a controller reads is auv/odometry, at sea as here: a navigation solution. The truth has
# a topic of its own only when it differs (a navigation error modelled, docs/navigation.md), so
# that a graph without one publishes, records and costs exactly what it did before.
TRUTH = Topic(
    "auv/truth/odometry",
    "nav_msgs/msg/Odometry",
    DATA_QOS,
    "plant",
    (),
    "the plant's true state at the stamp, when auv/odometry carries a navigation error (the "
    "record's x ... r; auv/odometry is then its nav_x ... nav_r)",
)
DISTURBANCE = Topic(
    "auv/disturbance",
    "geometry_msgs/msg/WrenchStamped",
    DATA_QOS,
    "plant",
    (),
    "ground truth: body disturbance acting at the stamp, force.x d_eu, force.y d_ev (N), "
    "torque.z d_er (N m)",
)
REFERENCE = Topic(
    "auv/reference",
    "trajectory_msgs/msg/MultiDOFJointTrajectory",
    DATA_QOS,
    "reference",
    ("controller",),
    "eta_d, eta_d', eta_d'' at the stamp (one point, joint 'eta_d', world frame), published "
    "one control period ahead",
)
MU = Topic(
    "auv/control/mu",
    "geometry_msgs/msg/WrenchStamped",
    DATA_QOS,
    "controller",
    ("actuator_channel",),
    "controller output to be quantized: force.x mu_u (N), torque.z mu_r (N m); the quantized link",
)
INTERNALS = Topic(
    "auv/controller/internals",
    "std_msgs/msg/Float64MultiArray",
    DATA_QOS,
    "controller",
    (),
    "labelled vector: stamp, then NAME_1, NAME_2 per pair the controller reports (the "
    "built-ins: s1, s2, alpha, beta, xi_hat, h_hat, |w|); optional: a controller may publish "
    "none",
)
TAU = Topic(
    "auv/actuator/tau",
    "geometry_msgs/msg/WrenchStamped",
    DATA_QOS,
    "actuator_channel",
    ("plant",),
    "applied input after quantizer, dead zone, saturation and faults: force.x tau_u, "
    "torque.z tau_r",
)
QUANTIZED = Topic(
    "auv/actuator/quantized",
    "geometry_msgs/msg/WrenchStamped",
    DATA_QOS,
    "actuator_channel",
    (),
    "quantizer output Q(mu): force.x, torque.z",
)
DEAD_ZONE = Topic(
    "auv/actuator/dead_zone",
    "geometry_msgs/msg/WrenchStamped",
    DATA_QOS,
    "actuator_channel",
    (),
    "dead-zone (and saturation) output tau_f: force.x, torque.z",
)
FAULT_TRUTH = Topic(
    "auv/fault_truth",
    "std_msgs/msg/Float64MultiArray",
    DATA_QOS,
    "actuator_channel",
    (),
    "labelled vector: stamp, gamma_u, gamma_r, chi_u, chi_r, locked_u, locked_r, safe, and the "
    "link model's state: age of the applied command (s), cumulative sent, delivered, lost, late, "
    "duplicated",
)
ACTUATORS = Topic(
    "auv/vehicle/actuators",
    "std_msgs/msg/Float64MultiArray",
    DATA_QOS,
    "plant",
    (),
    "labelled vector: stamp, then per actuator of the vehicle act_NAME_setpoint, _state, _output "
    "(rad/s and N for a thruster, rad for a fin) and alloc_scale; none for ideal actuators",
)
DIAGNOSTICS = Topic(
    "diagnostics",
    "diagnostic_msgs/msg/DiagnosticArray",
    DATA_QOS,
    "all",
    (),
    "status of every node: run state, fail-safe events, link statistics, loop latency",
)

# The 3D scene (standard types, auv_ftc_ros/builders/recording/scene.py): written into every bag by
# the recorder (and by sim --bag), sent to Foxglove clients by the live view; not published on DDS
# (tf2_msgs has no Python wheel). Relative names: /tf in the default graph, /NAME/tf otherwise.
SCENE_TF = Topic(
    "tf",
    "tf2_msgs/msg/TFMessage",
    DATA_QOS,
    "recorder",
    (),
    "odom -> base_link at the scene rate (REP-105)",
)
SCENE_MARKERS = Topic(
    "auv/scene/markers",
    "visualization_msgs/msg/MarkerArray",
    DATA_QOS,
    "recorder",
    (),
    "hull (coloured by fault state), heading, reference point, trails, tau against mu arrows",
)
SCENE_TOPICS = (SCENE_TF, SCENE_MARKERS)
DEFAULT_SCENE_RATE_HZ = 30.0  # a live view, of wall time
# in a bag, of simulated time: 10 frames per simulated second costs about 1 ms each when the
# bag is closed (a 200 s run: 2 s), and replays smoothly
BAG_SCENE_RATE_HZ = 10.0

TOPICS = (
    CLOCK,
    ODOMETRY,
    TRUTH,
    DISTURBANCE,
    REFERENCE,
    MU,
    INTERNALS,
    TAU,
    QUANTIZED,
    DEAD_ZONE,
    FAULT_TRUTH,
    ACTUATORS,
    DIAGNOSTICS,
)
# published once per control sample by a node of the graph: a sample is complete when it has all
PER_SAMPLE = (
    ODOMETRY,
    TRUTH,
    DISTURBANCE,
    REFERENCE,
    MU,
    INTERNALS,
    TAU,
    QUANTIZED,
    DEAD_ZONE,
    FAULT_TRUTH,
    ACTUATORS,
)
# of those, what a sample may lack: an external controller's internals, the actuators of a
# vehicle with ideal actuators (the paper's), the truth of a run without navigation error
OPTIONAL = (INTERNALS, ACTUATORS, TRUTH)
# rclpy's own global topics, recorded beside the contract's
PARAMETER_EVENTS = Topic(
    "/parameter_events",
    "rcl_interfaces/msg/ParameterEvent",
    DATA_QOS,
    "all",
    (),
    "parameter changes of every node (rclpy)",
)
ROSOUT = Topic(
    "/rosout", "rcl_interfaces/msg/Log", DATA_QOS, "all", (), "log messages of every node (rclpy)"
)
RECORDED = (*TOPICS, PARAMETER_EVENTS, ROSOUT)

FOREIGN = "/_foreign"  # bag topic suffix for samples of publishers a pinned reader dropped
COMMAND_TOPICS = (MU, TAU)  # their foreign samples are metrics.json's foreign_commands
# what a node of the graph says on diagnostics before its first sample
# (auv_msgs_py.node_tools.SourceGuard); the launcher starts the plant once every node said the first
SOURCES_RESOLVED, RESOLVING_SOURCES = "sources resolved", "resolving sources"
# ... and, with the first, per topic it publishes, the nodes whose readers its writer matched:
# key READERS + topic name, value the node names, space-separated
READERS = "readers."
START_SERVICE = "plant/start"  # std_srvs/Trigger, the plant's: start once the graph is connected
START_WAITING = "waiting for readers"  # plant/start's answer while a hand-off lacks its reader
# what the plant says on diagnostics when a live change of its faults (actuator.NAME.fault.*,
# navigation.Q.fault.*) takes effect, stamped with the sample from which it acts: the keys are
# that sample's time and the first time the plant's faults then act ("none": they do not), both
# simulated (s). Its faults are in no per-sample topic, so this is the record of their onset.
FAULTS_CHANGED = "faults changed"
ACTS_FROM_KEY, ONSET_KEY = "acts_from_s", "onset_s"

# labelled-vector layouts (Float64MultiArray, dim[0].label = comma-separated names)
INTERNALS_PAIRS = ("s1", "s2", "alpha", "beta", "xi_hat", "h_hat", "w_norm")  # per channel _1, _2
INTERNALS_FIELDS = ("stamp_s", *(f"{n}_{i}" for n in INTERNALS_PAIRS for i in (1, 2)))
# the link model's state per sample (core/link.py): the applied command's age, cumulative counts
LINK_FIELDS = (
    "link_age_s",
    "link_sent",
    "link_delivered",
    "link_lost",
    "link_late",
    "link_duplicated",
)
FAULT_TRUTH_FIELDS = (
    "stamp_s",
    "gamma_u",
    "gamma_r",
    "chi_u",
    "chi_r",
    "locked_u",
    "locked_r",
    "safe",
    *LINK_FIELDS,
)
INTERNALS_LABEL = ",".join(INTERNALS_FIELDS).encode()  # dim[0].label, as the CDR fast path packs it
FAULT_TRUTH_LABEL = ",".join(FAULT_TRUTH_FIELDS).encode()


class FaultTruth(NamedTuple):
    """One channel's fault ground truth as the record carries it (the core's ``FaultState``
    has these fields and its activation besides).
    """

    gamma: float
    chi: float
    locked: bool

    @property
    def acting(self) -> bool:
        """Whether a fault acts on the channel: a loss, a bias or a lock (the healthy truth is
        ``gamma = 1``, ``chi = 0``, unlocked).
        """
        return self.gamma != 1.0 or self.chi != 0.0 or self.locked


def fault_truth_row(
    stamp_s: float, faults: Sequence[Any], safe: bool, link: Sequence[float]
) -> list[float]:
    """The values of one ``auv/actuator/fault_truth`` message, in :data:`FAULT_TRUTH_FIELDS`'
    order: the stamp, the channels' faults (``gamma``, ``chi``, ``locked`` per channel of
    :data:`CHANNELS`), whether the channel failed safe, and the link's fields
    (:data:`LINK_FIELDS`).
    """
    named: dict[str, float] = {"stamp_s": stamp_s, "safe": float(safe)}
    for ch, f in zip(CHANNELS, faults, strict=True):
        named[f"gamma_{ch}"], named[f"chi_{ch}"] = f.gamma, f.chi
        named[f"locked_{ch}"] = float(f.locked)
    named.update(zip(LINK_FIELDS, map(float, link), strict=True))
    return [named[k] for k in FAULT_TRUTH_FIELDS]


def fault_truth_parts(
    values: Mapping[str, float],
) -> tuple[tuple[FaultTruth, FaultTruth], bool, tuple[float, ...]]:
    """:func:`fault_truth_row`'s arguments back from a message's labelled values (a recording
    made before the link model has no link fields: NaN; nor the lock and fail-safe flags: off).
    """
    u, r = (
        FaultTruth(values[f"gamma_{ch}"], values[f"chi_{ch}"], bool(values.get(f"locked_{ch}")))
        for ch in CHANNELS
    )
    link = tuple(values.get(k, math.nan) for k in LINK_FIELDS)
    return (u, r), bool(values.get("safe")), link


# The run record (timeseries.npz of sim, sil and analyze): one array per signal per control
# sample, these first, then NAME_1, NAME_2 for each pair of internals the controller reports
# (reported_internals: the built-ins' INTERNALS_PAIRS first, then a plug-in's by name).
# one line per group (time and state, hand point and reference, the chain's signals, disturbance,
# fault truth, link): the grouping is the layout's meaning, so the formatter leaves it alone
SERIES_SIGNALS = (
    "t", "x", "y", "psi", "u", "v", "r", "x1", "y1", "x_d", "y_d",
    "mu_u", "mu_r", "q_u", "q_r", "tau_f_u", "tau_f_r", "tau_u", "tau_r",
    "d_u", "d_v", "d_r", "gamma_u", "gamma_r", "chi_u", "chi_r", *LINK_FIELDS,
)  # fmt: skip
# a run with a navigation error records what the controller read beside the truth, after the
# vehicle's actuator signals: auv/odometry's state (auv/truth/odometry is then x ... r)
NAV_SIGNALS = tuple(f"nav_{name}" for name in STATE_NAMES)


def series_row(
    t: Any,
    state: Sequence[Any],
    hand: Sequence[Any],
    ref_pos: Sequence[Any],
    mu: Sequence[Any],
    chain: Any,
    disturbance: Sequence[Any],
    link: Sequence[Any],
) -> tuple[Any, ...]:
    """One sample of the run record, in :data:`SERIES_SIGNALS`' order (the one place the order
    is written; every loop builds its rows here): time, the measured ``state`` ``[x, y, psi, u,
    v, r]``, the ``hand`` point ``(x1, y1)``, the reference position, ``mu``, the actuator
    chain's output (``q``, ``dead_zone``, ``tau`` pairs and ``faults`` with ``gamma``, ``chi``),
    the body ``disturbance`` and the link's fields (:data:`LINK_FIELDS`). Floats for one run,
    arrays over the runs for a batch.
    """
    fu, fr = chain.faults
    return (
        t,
        *state,
        *hand,
        *ref_pos,
        *mu,
        *chain.q,
        *chain.dead_zone,
        *chain.tau,
        *disturbance,
        fu.gamma,
        fr.gamma,
        fu.chi,
        fr.chi,
        *link,
    )


def reported_internals(names: Iterable[str]) -> list[str]:
    """The order a controller's internals are recorded in: those of :data:`INTERNALS_PAIRS`
    first (in its order), then any others (a plug-in's) by name.

    Raises:
        ValueError: a name that is not an identifier, or ``stamp_s`` (the label's first field).

    """
    names = list(names)
    for name in names:
        if not name.isidentifier() or name == "stamp_s":
            raise ValueError(
                f"internals {name!r}: a pair is named by an identifier that no "
                "recorded signal has (recorded as NAME_1, NAME_2)"
            )
    standard = [n for n in INTERNALS_PAIRS if n in names]
    return [*standard, *sorted(n for n in set(names) if n not in INTERNALS_PAIRS)]


def series_keys(internals: Iterable[str]) -> list[str]:
    """The run record's keys for a controller reporting ``internals`` (names of pairs)."""
    pairs = [f"{n}_{i}" for n in reported_internals(internals) for i in (1, 2)]
    return [*SERIES_SIGNALS, *pairs]


def internals_message(
    stamp_s: float, internals: Mapping[str, tuple[float, float]]
) -> tuple[bytes, list[float]]:
    """The label and values of ``auv/controller/internals`` for one sample: the built-ins'
    fixed layout (:data:`INTERNALS_LABEL`, NaN for a pair not reported) when every name is one
    of :data:`INTERNALS_PAIRS`, else ``stamp_s,NAME_1,NAME_2,...`` in
    :func:`reported_internals`' order.
    """
    if all(n in INTERNALS_PAIRS for n in internals):
        row = [stamp_s]
        for name in INTERNALS_PAIRS:
            row.extend(internals.get(name, (math.nan, math.nan)))
        return INTERNALS_LABEL, row
    names = reported_internals(internals)
    label = ",".join(["stamp_s", *(f"{n}_{i}" for n in names for i in (1, 2))]).encode()
    return label, [stamp_s, *(float(v) for n in names for v in internals[n])]


DEFAULT_WORLD_FRAME = "odom"
DEFAULT_BODY_FRAME = "base_link"


def normalize_namespace(namespace: str) -> str:
    """``''`` or ``/`` for the root, else ``/NAME`` (``auv1`` -> ``/auv1``; a trailing ``/`` is
    dropped).

    Raises:
        ValueError: for a name ROS would refuse (empty tokens, characters other than letters,
            digits and ``_``, a token starting with a digit).

    """
    ns = namespace.strip().strip("/")
    if not ns:
        return ""
    for token in ns.split("/"):
        if not token or not (token[0].isalpha() or token[0] == "_"):
            raise ValueError(f"invalid namespace {namespace!r}: tokens start with a letter or _")
        if not all(ch.isalnum() or ch == "_" for ch in token):
            raise ValueError(f"invalid namespace {namespace!r}: use letters, digits and _ only")
    return "/" + ns


def resolve(name: str, namespace: str = "") -> str:
    """The absolute name of contract topic or node ``name`` in a graph under ``namespace``.

    ``/clock`` resolves to ``/NAMESPACE/clock`` (the remap of :func:`clock_remap`); other
    absolute names (``/parameter_events``) stay as they are.
    """
    ns = normalize_namespace(namespace)
    if name == CLOCK.name:
        return ns + CLOCK.name
    if name.startswith("/"):
        return name
    return f"{ns}/{name}"


def clock_remap(namespace: str) -> list[str]:
    """The ``--ros-args`` remap rule that gives a namespaced graph its own clock (empty for the
    root namespace).
    """
    ns = normalize_namespace(namespace)
    return ["-r", f"{CLOCK.name}:={ns}{CLOCK.name}"] if ns else []
