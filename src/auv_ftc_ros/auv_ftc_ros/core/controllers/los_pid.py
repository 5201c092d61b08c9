"""What a marine engineer would use instead: line-of-sight guidance on the reference path with
along-track speed control, and PI autopilots with anti-windup on surge speed and yaw rate
(heading through a rate-limited outer loop). Fossen, *Handbook of Marine Craft Hydrodynamics and
Motion Control*, 2nd ed., 2021: LOS guidance and course control with sideslip compensation
(ch. 12), PID autopilots with model feedforward (ch. 15).

No knowledge of faults, dead zone or quantizer; the nominal hull model (the context's, Section IV
values) is known, as from sea trials, and used for feedforward and for the turning limit. Per
sample:

- guidance: the controlled point ``P = p + l e_psi`` (the scored point of eq. (8) by default) in
  the reference's path frame (tangent ``chi_p`` of ``eta_d'``): along-track ``x_e``, cross-track
  ``y_e``; LOS course ``chi_d = chi_p - atan(y_e / lookahead)``; surge command
  ``u_d = (U_ref - k_x x_e) / cos(chi_d - chi_p)`` within ``[0, u_max]``, so the point keeps pace
  with the moving reference along the path; no forward speed while the heading is more than 90
  degrees off (``u_d cos+(heading error)``);
- heading: ``psi_d = chi_d - beta`` with the measured sideslip ``beta = atan2(v, u)`` (the course
  is ``psi + beta``); yaw-rate command ``r_d = r_ff + r_max tanh(k_psi e_psi / r_max)``, with
  ``r_ff`` the reference's turn rate, ``r_max`` the smaller of ``yaw_rate_max`` and the nominal
  hull's turning limit at the current speed (the steady turn needs a yaw moment of
  ``|d33 - (m22 - m11)(m11/d22) u^2| |r|``: this hull is directionally unstable above 0.71 m/s);
- autopilots: ``tau_r = m33 (kp e_r + ki int e_r) + d33 r - (m11 - m22) u v`` and
  ``tau_u = m11 (kp e_u + ki int e_u) + d11 u_d - m22 v r`` (nominal model feedforward of (2)-(3),
  the Munk moment compensated), each bounded by ``mu_max`` with conditional integration
  (anti-windup: the integral stops while the command saturates in the direction of the error).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

from auv_ftc_ros.core.controllers.base import ControlOutput
from auv_ftc_ros.core.controllers.plugin import ControllerContext, gain
from auv_ftc_ros.core.ops import SCALAR, Ops
from auv_ftc_ros.core.yaw_damping import reference_turn_rate
from auv_msgs_py.state import hand_point


@dataclass(frozen=True)
class LosPidGains:
    """Guidance and autopilot gains; the nominal hull is the context's
    (:class:`auv_msgs_py.hull.Hull`).
    """

    # the tuning is explained in docs/controller.md, sec. 9
    l: float = gain(
        0.12, "controlled point ahead of the centre: the scored point of eq. (8)", unit="m"
    )
    lookahead_time: float = gain(
        3.0, "LOS lookahead Delta as a time: U_ref times this", unit="s"
    )  # at least lookahead_min
    lookahead_min: float = gain(3.0, "smallest LOS lookahead", unit="m")
    along_gain: float = gain(0.3, "along-track speed correction k_x", unit="1/s")
    u_min_share: float = gain(
        0.5, "the surge command stays above this share of the reference speed"
    )  # keep steering
    u_max: float = gain(10.0, "surge speed command limit", unit="m/s")
    heading_gain: float = gain(2.0, "yaw-rate command per rad of heading error", unit="1/s")
    yaw_rate_max: float = gain(
        1.0, "yaw-rate command limit at low speed", unit="rad/s"
    )  # the turning limit caps it at speed
    turn_margin: float = gain(
        0.6, "share of mu_max a steady turn may take, in (0, 1]"
    )  # the rest corrects
    yaw_kp: float = gain(20.0, "yaw-rate loop proportional gain", unit="1/s")
    yaw_ki: float = gain(2.0, "yaw-rate loop integral gain", unit="1/s^2")
    surge_kp: float = gain(4.0, "surge-speed loop proportional gain", unit="1/s")
    surge_ki: float = gain(0.3, "surge-speed loop integral gain", unit="1/s^2")
    mu_max: tuple[float, float] = gain((2000.0, 1500.0), "bound on |mu| per channel", unit="N, N m")

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            for v in value if isinstance(value, tuple) else (value,):
                if not (math.isfinite(v) and v > 0.0):
                    raise ValueError(f"los_pid {f.name} must be finite and > 0, got {value!r}")
        if not self.turn_margin <= 1.0:
            raise ValueError(f"los_pid turn_margin must be <= 1, got {self.turn_margin!r}")


def wrap(a: Any, ops: Ops = SCALAR) -> Any:
    """An angle wrapped to (-pi, pi] (PythonVehicleSimulator's ``ssa``)."""
    return ops.atan2(ops.sin(a), ops.cos(a))


class LosPidLaw:
    """LOS guidance + PI autopilots (see the module docstring), written once against ``ops``:
    floats in one run, arrays over the runs in the batch engine
    (:mod:`auv_ftc_ros.core.controllers.plugin`).

    Args:
        gains: guidance and autopilot gains.
        context: the control period ``Ts`` is the integrators' step.
        ops: the operations to compute with.

    """

    def __init__(self, gains: LosPidGains, context: ControllerContext, ops: Ops = SCALAR) -> None:
        if not context.control_period > 0.0:
            raise ValueError("control_period must be > 0")
        self.gains, self.ops = gains, ops
        self.control_period = context.control_period
        self.hull = context.nominal  # the feedforward's and the turn limit's model
        self.reset()

    def reset(self) -> None:
        """Integrators to zero."""
        self.int_u = self.ops.zeros()
        self.int_r = self.ops.zeros()

    def retune(self, gains: LosPidGains) -> None:
        """Adopt new gains, keeping the integrators."""
        self.gains = gains

    def turn_limit(self, u: Any) -> Any:
        """The largest steady yaw rate (rad/s) the nominal hull sustains at surge speed ``u`` with
        ``turn_margin`` of the moment bound (linear sway-yaw model, eqs. (2b), (2c)).
        """
        g, h, ops = self.gains, self.hull, self.ops
        per_rad = ops.abs(h.d33 - (h.m22 - h.m11) * (h.m11 / h.d22) * u * u)
        return g.turn_margin * g.mu_max[1] / ops.maximum(per_rad, 1e-9)

    def compute(self, t: float, state: Sequence[Any], ref: Any) -> ControlOutput:
        """Guidance, then the two autopilots (one integrator step each)."""
        g, ts, ops = self.gains, self.control_period, self.ops
        x, y, psi, u, v, r = state
        c, s = ops.cos(psi), ops.sin(psi)
        x1, y1 = hand_point(x, y, c, s, g.l)  # (8)
        ex, ey = x1 - ref.pos[0], y1 - ref.pos[1]
        vx, vy = ref.vel
        speed = ops.hypot(vx, vy)
        # the path frame at the reference point; at rest, the direction towards the reference
        chi_p = ops.where(speed > 1e-6, ops.atan2(vy, vx), ops.atan2(-ey, -ex))
        cp, sp = ops.cos(chi_p), ops.sin(chi_p)
        along, cross = cp * ex + sp * ey, -sp * ex + cp * ey
        lookahead = ops.maximum(g.lookahead_min, g.lookahead_time * speed)
        angle = -ops.atan2(cross, lookahead)  # LOS: chi_d - chi_p
        chi_d = chi_p + angle
        beta = ops.where(u > 0.5, ops.atan2(v, u), 0.0)
        e_psi = wrap(chi_d - beta - psi, ops)
        u_ref = (speed - g.along_gain * along) / ops.cos(angle)
        u_d = ops.minimum(ops.maximum(u_ref, g.u_min_share * speed), g.u_max) * ops.maximum(
            ops.cos(e_psi), 0.0
        )
        r_max = ops.minimum(g.yaw_rate_max, self.turn_limit(u))
        r_d = reference_turn_rate(ref.vel, ref.acc, ops) + r_max * ops.tanh(
            g.heading_gain * e_psi / r_max
        )
        e_r, e_u = r_d - r, u_d - u
        h = self.hull
        tau_r = (
            h.m33 * (g.yaw_kp * e_r + g.yaw_ki * self.int_r) + h.d33 * r - (h.m11 - h.m22) * u * v
        )
        tau_u = h.m11 * (g.surge_kp * e_u + g.surge_ki * self.int_u) + h.d11 * u_d - h.m22 * v * r
        mu_u, mu_r = ops.saturate(tau_u, g.mu_max[0]), ops.saturate(tau_r, g.mu_max[1])
        # conditional integration: not while the command is held at its bound by the error
        hold_r = (mu_r != tau_r) & ((mu_r > 0.0) == (e_r > 0.0))
        hold_u = (mu_u != tau_u) & ((mu_u > 0.0) == (e_u > 0.0))
        self.int_r = ops.where(hold_r, self.int_r, self.int_r + ts * e_r)
        self.int_u = ops.where(hold_u, self.int_u, self.int_u + ts * e_u)
        return ControlOutput((mu_u, mu_r), {"s1": (ex, ey)})
