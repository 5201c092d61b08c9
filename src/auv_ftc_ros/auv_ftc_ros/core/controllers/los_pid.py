"""What a marine engineer would use instead: line-of-sight guidance on the reference path with
along-track speed control, and PI autopilots with anti-windup on surge speed and yaw rate
(heading through a rate-limited outer loop). Fossen, *Handbook of Marine Craft Hydrodynamics and
Motion Control*, 2nd ed., 2021: LOS guidance and course control with sideslip compensation
(ch. 12), PID autopilots with model feedforward (ch. 15).

No knowledge of faults, dead zone or quantizer; the nominal hull model (Section IV values) is
known, as from sea trials, and used for feedforward and for the turning limit. Per sample:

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
from auv_ftc_ros.core.controllers.plugin import ControllerContext
from auv_ftc_ros.core.ops import SCALAR, Ops
from auv_ftc_ros.core.yaw_damping import reference_turn_rate


@dataclass(frozen=True)
class LosPidGains:
    """Guidance and autopilot gains (the tuning is explained in docs/controller.md, sec. 9)."""

    l: float = 0.12  # m, the controlled point ahead of the centre (eq. (8))
    lookahead_time: float = 3.0  # s, LOS lookahead Delta = U_ref * this (at least lookahead_min)
    lookahead_min: float = 3.0  # m
    along_gain: float = 0.3  # 1/s, along-track speed correction k_x
    u_min_share: float = 0.5  # the surge command stays above this share of U_ref (keep steering)
    u_max: float = 10.0  # m/s, surge speed command limit
    heading_gain: float = 2.0  # 1/s, k_psi: yaw-rate command per rad of heading error
    yaw_rate_max: float = 1.0  # rad/s, at low speed (the turning limit caps it at speed)
    turn_margin: float = 0.6  # share of mu_max the steady turn may take (the rest corrects)
    yaw_kp: float = 20.0  # 1/s, yaw-rate loop bandwidth
    yaw_ki: float = 2.0  # 1/s^2
    surge_kp: float = 4.0  # 1/s, surge-speed loop bandwidth (the along-track error: sec. 9)
    surge_ki: float = 0.3  # 1/s^2
    mu_max: tuple[float, float] = (2000.0, 1500.0)  # N, N m: the command bound
    m11: float = 200.0  # the nominal hull model (Section IV)
    m22: float = 250.0
    m33: float = 80.0
    d11: float = 70.0
    d22: float = 100.0
    d33: float = 50.0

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
        g, ops = self.gains, self.ops
        per_rad = ops.abs(g.d33 - (g.m22 - g.m11) * (g.m11 / g.d22) * u * u)
        return g.turn_margin * g.mu_max[1] / ops.maximum(per_rad, 1e-9)

    def compute(self, t: float, state: Sequence[Any], ref: Any) -> ControlOutput:
        """Guidance, then the two autopilots (one integrator step each)."""
        g, ts, ops = self.gains, self.control_period, self.ops
        x, y, psi, u, v, r = state
        c, s = ops.cos(psi), ops.sin(psi)
        ex, ey = x + g.l * c - ref.pos[0], y + g.l * s - ref.pos[1]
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
        tau_r = (g.m33 * (g.yaw_kp * e_r + g.yaw_ki * self.int_r) + g.d33 * r
                 - (g.m11 - g.m22) * u * v)  # fmt: skip
        tau_u = g.m11 * (g.surge_kp * e_u + g.surge_ki * self.int_u) + g.d11 * u_d - g.m22 * v * r
        mu_u, mu_r = ops.saturate(tau_u, g.mu_max[0]), ops.saturate(tau_r, g.mu_max[1])
        # conditional integration: not while the command is held at its bound by the error
        hold_r = (mu_r != tau_r) & ((mu_r > 0.0) == (e_r > 0.0))
        hold_u = (mu_u != tau_u) & ((mu_u > 0.0) == (e_u > 0.0))
        self.int_r = ops.where(hold_r, self.int_r, self.int_r + ts * e_r)
        self.int_u = ops.where(hold_u, self.int_u, self.int_u + ts * e_u)
        return ControlOutput((mu_u, mu_r), {"s1": (ex, ey)})
