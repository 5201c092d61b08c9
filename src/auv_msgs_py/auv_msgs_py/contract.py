"""The topic contract of the auv-ftc node graph: names, types, QoS, who publishes, who listens.

Every node imports its topics from here, and ``docs/interfaces.md`` documents the same table.
Standard ``common_interfaces`` messages only. Frames follow REP-103/105: an ENU world frame
(``odom``) and a FLU body frame (``base_link``); the paper's ``(x, y, psi, u, v, r)`` have the same
kinematics in NED/FRD and ENU/FLU (errata), so they are published as they are.
"""

from __future__ import annotations

from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

# Reliable, volatile, deep enough that a lock-step burst or a slow subscriber never drops a sample.
DATA_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# rclpy's time source subscribes /clock best effort, depth 1; a reliable writer matches it.
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

NODES = ("plant", "reference", "actuator_channel", "controller")


@dataclass(frozen=True)
class Topic:
    """One topic of the contract."""

    name: str
    msg_type: type
    qos: QoSProfile
    publisher: str
    subscribers: tuple[str, ...]
    description: str


CLOCK = Topic("/clock", Clock, CLOCK_QOS, "plant", ("reference", "actuator_channel"),
              "simulated time; every node runs with use_sim_time")  # fmt: skip
ODOMETRY = Topic(
    "/auv/odometry", Odometry, DATA_QOS, "plant", ("controller",),
    "state at the stamp: pose x, y (m), yaw psi (quaternion); body twist u, v (m/s), r (rad/s)",
)  # fmt: skip
DISTURBANCE = Topic(
    "/auv/disturbance", WrenchStamped, DATA_QOS, "plant", (),
    "ground truth: body disturbance acting at the stamp, force.x d_eu, force.y d_ev (N), "
    "torque.z d_er (N m)",
)  # fmt: skip
REFERENCE = Topic(
    "/auv/reference", MultiDOFJointTrajectory, DATA_QOS, "reference", ("controller",),
    "eta_d, eta_d', eta_d'' at the stamp (one point, joint 'eta_d', world frame), published "
    "one control period ahead",
)  # fmt: skip
MU = Topic(
    "/auv/control/mu", WrenchStamped, DATA_QOS, "controller", ("actuator_channel",),
    "controller output to be quantized: force.x mu_u (N), torque.z mu_r (N m); the quantized link",
)  # fmt: skip
INTERNALS = Topic(
    "/auv/controller/internals", Float64MultiArray, DATA_QOS, "controller", (),
    "labelled vector: stamp, s1, s2, alpha, beta, xi_hat, h_hat, |w| per channel",
)  # fmt: skip
TAU = Topic(
    "/auv/actuator/tau", WrenchStamped, DATA_QOS, "actuator_channel", ("plant",),
    "applied input after quantizer, dead zone, saturation and faults: force.x tau_u, "
    "torque.z tau_r",
)  # fmt: skip
QUANTIZED = Topic(
    "/auv/actuator/quantized", WrenchStamped, DATA_QOS, "actuator_channel", (),
    "quantizer output Q(mu): force.x, torque.z",
)  # fmt: skip
DEAD_ZONE = Topic(
    "/auv/actuator/dead_zone", WrenchStamped, DATA_QOS, "actuator_channel", (),
    "dead-zone (and saturation) output tau_f: force.x, torque.z",
)  # fmt: skip
FAULT_TRUTH = Topic(
    "/auv/fault_truth", Float64MultiArray, DATA_QOS, "actuator_channel", (),
    "labelled vector: stamp, gamma_u, gamma_r, chi_u, chi_r, locked_u, locked_r, safe",
)  # fmt: skip
DIAGNOSTICS = Topic(
    "/diagnostics", DiagnosticArray, DATA_QOS, "all", (),
    "status of every node: run state, fail-safe events, link statistics, loop latency",
)  # fmt: skip

TOPICS = (CLOCK, ODOMETRY, DISTURBANCE, REFERENCE, MU, INTERNALS, TAU, QUANTIZED, DEAD_ZONE,
          FAULT_TRUTH, DIAGNOSTICS)  # fmt: skip

# labelled-vector layouts (Float64MultiArray, dim[0].label = comma-separated names)
INTERNALS_PAIRS = ("s1", "s2", "alpha", "beta", "xi_hat", "h_hat", "w_norm")  # per channel _1, _2
INTERNALS_FIELDS = ("stamp_s", *(f"{n}_{i}" for n in INTERNALS_PAIRS for i in (1, 2)))
FAULT_FIELDS = ("stamp_s", "gamma_u", "gamma_r", "chi_u", "chi_r", "locked_u", "locked_r", "safe")
INTERNALS_LABEL = ",".join(INTERNALS_FIELDS).encode()  # dim[0].label, as the CDR fast path packs it
FAULT_LABEL = ",".join(FAULT_FIELDS).encode()

DEFAULT_WORLD_FRAME = "odom"
DEFAULT_BODY_FRAME = "base_link"
START_SERVICE = "/plant/start"  # std_srvs/Trigger: start the run once the graph is connected
