#!/usr/bin/env python3
"""An external controller node for ``auv-ftc sil --exec controller=...``: it imports nothing from
auv-ftc (rclpy and the standard message packages only), so the same contract can be kept by a
node in any language. It computes the example plug-in's law (``hand_pd``,
``examples/auv_ftc_example_controller``) with the same arithmetic in the same order, so a
lock-step run with it equals ``auv-ftc sim --controller hand_pd`` bit for bit.

The contract (docs/interfaces.md, docs/your-controller.md):

- subscribe ``auv/odometry`` (nav_msgs/Odometry: pose x, y and the yaw quaternion, body twist
  u, v, r) and ``auv/reference`` (trajectory_msgs/MultiDOFJointTrajectory: one point, eta_d,
  eta_d', eta_d''; published one control period ahead), reliable, volatile, depth 1000;
- for each odometry stamp, publish exactly one ``auv/control/mu`` (geometry_msgs/WrenchStamped:
  force.x mu_u, torque.z mu_r) with the *same* stamp, once the reference of that stamp is there;
  a stamp seen again (the plant resends after 1 s without an answer) is answered again with the
  same command, never recomputed;
- optionally publish ``auv/controller/internals`` (std_msgs/Float64MultiArray, the layout's
  first dim label ``stamp_s,NAME_1,NAME_2,...``): recorded as it comes.

Run it alone with ``python3 hand_pd_node.py --ros-args -r __node:=controller``.
"""

from __future__ import annotations

import math

import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory

QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE
)
NOMINAL = dict(m11=200.0, m22=250.0, m33=80.0, d11=70.0, d22=100.0, d33=50.0)  # Section IV
GAINS = dict(kp=4.0, kd=4.0, width=2.0, yaw_damping=20.0)
MU_MAX = (2000.0, 1500.0)
LABEL = "stamp_s,s1_1,s1_2,hand_accel_1,hand_accel_2"


def saturate(x: float, bound: float) -> float:
    """``x`` within ``[-bound, bound]``; a non-finite ``x`` unchanged (the channel refuses it)."""
    if -bound <= x <= bound or not math.isfinite(x):
        return x
    return bound if x > 0.0 else -bound


def hand_pd(g: dict[str, float], l: float, state: list[float], pos, vel, acc):
    """The law of ``examples/auv_ftc_example_controller`` on floats."""
    m = NOMINAL
    x, y, psi, u, v, r = state
    c, s = math.cos(psi), math.sin(psi)
    w = v + l * r
    ex, ey = x + l * c - pos[0], y + l * s - pos[1]
    dx, dy = u * c - w * s - vel[0], u * s + w * c - vel[1]
    ax = acc[0] - g["kp"] * g["width"] * math.tanh(ex / g["width"]) - g["kd"] * dx
    ay = acc[1] - g["kp"] * g["width"] * math.tanh(ey / g["width"]) - g["kd"] * dy
    bu, bw = c * ax + s * ay, -s * ax + c * ay
    f1 = ((m["m22"] - m["m11"]) / m["m11"]) * v * r - (m["d11"] / m["m11"]) * u - l * r * r
    f2 = (
        ((m["m22"] - m["m11"]) / m["m22"]) * u * r
        - (m["d22"] / m["m22"]) * v
        + (l / m["m33"]) * ((m["m11"] - m["m22"]) * u * v - m["d33"] * r)
    )
    tau_u = m["m11"] * (bu - f1)
    tau_r = (m["m33"] / l) * (bw - f2) - g["yaw_damping"] * r
    return (saturate(tau_u, MU_MAX[0]), saturate(tau_r, MU_MAX[1])), (ex, ey, ax, ay)


class HandPdNode(Node):
    """Pairs odometry and reference by stamp and answers each stamp once."""

    def __init__(self) -> None:
        super().__init__("controller")
        # the params file auv-ftc sil passes carries these (hand_pd.* when the plug-in is
        # installed beside auv-ftc; the defaults otherwise)
        self.l = self.declare_parameter("scenario.hand_offset", 0.12).value
        self.gains = {k: self.declare_parameter(f"hand_pd.{k}", v).value for k, v in GAINS.items()}
        self.add_post_set_parameters_callback(self._retune)
        self.pub_mu = self.create_publisher(WrenchStamped, "auv/control/mu", QOS)
        self.pub_int = self.create_publisher(Float64MultiArray, "auv/controller/internals", QOS)
        self.create_subscription(Odometry, "auv/odometry", self._on_odom, QOS)
        self.create_subscription(MultiDOFJointTrajectory, "auv/reference", self._on_ref, QOS)
        self.refs: dict[int, tuple] = {}
        self.odom: dict[int, tuple] = {}
        self.sent: dict[int, WrenchStamped] = {}  # stamp -> the command already sent

    def _retune(self, params) -> None:
        for p in params:
            if p.name.startswith("hand_pd.") and p.name[8:] in self.gains:
                self.gains[p.name[8:]] = p.value

    @staticmethod
    def _ns(stamp) -> int:
        return stamp.sec * 1_000_000_000 + stamp.nanosec

    def _on_ref(self, msg: MultiDOFJointTrajectory) -> None:
        pt = msg.points[0]
        t, v, a = pt.transforms[0].translation, pt.velocities[0].linear, pt.accelerations[0].linear
        ns = self._ns(msg.header.stamp)
        self.refs[ns] = ((t.x, t.y), (v.x, v.y), (a.x, a.y))
        if ns in self.odom:
            self._answer(ns, *self.odom.pop(ns))

    def _on_odom(self, msg: Odometry) -> None:
        ns = self._ns(msg.header.stamp)
        if ns in self.sent:  # a resent sample: the same answer, no second step
            self.pub_mu.publish(self.sent[ns])
            return
        p, q, tw = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
        psi = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        state = [p.x, p.y, psi, tw.linear.x, tw.linear.y, tw.angular.z]
        if ns in self.refs:
            self._answer(ns, msg.header, state)
        else:
            self.odom[ns] = (msg.header, state)

    def _answer(self, ns: int, header, state: list[float]) -> None:
        pos, vel, acc = self.refs.pop(ns)
        for old in [k for k in self.refs if k < ns]:
            del self.refs[old]
        mu, internals = hand_pd(self.gains, self.l, state, pos, vel, acc)
        out = WrenchStamped()
        out.header.stamp, out.header.frame_id = header.stamp, "base_link"
        out.wrench.force.x, out.wrench.torque.z = mu
        self.pub_mu.publish(out)  # the critical path first
        self.sent = {k: m for k, m in self.sent.items() if k >= ns - 100_000_000}
        self.sent[ns] = out
        arr = Float64MultiArray(data=[ns / 1e9, *internals])
        arr.layout.dim = [MultiArrayDimension(label=LABEL, size=len(arr.data), stride=1)]
        self.pub_int.publish(arr)


def main() -> None:
    """Spin the node until Ctrl-C or SIGTERM (the launcher's stop)."""
    rclpy.init()
    node = HandPdNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
