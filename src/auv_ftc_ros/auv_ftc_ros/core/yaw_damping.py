"""Yaw-rate damping of the hand-point output beyond a dead band (a practical fix, not in the paper).

Why (``docs/controller.md``, section 8): the hand-point velocity the laws feed back is
``eta1' = R(psi) [u, v + l r]``. Its body-lateral part answers a yaw rate in two ways: at once
through ``l r`` (``l = 0.12 m``: weak), and within the sway time constant ``m22 / d22`` through
the sway the turn induces at surge speed ``u``, ``v ~ -(m11 / d22) u r`` (eq. (2b) at rest).
Their sum has the gain ``l - (m11 / d22) u``: at any speed above ``l d22 / m11`` (0.06 m/s here)
the lateral channel feeds the yaw rate back with the wrong sign. The hull is also directionally
unstable above ``sqrt(d22 d33 / (m11 (m22 - m11)))`` (0.71 m/s: Munk moment ``(m11 - m22) u v``),
so once the yaw moment saturates (1500 N m) a large yaw rate cannot be stopped and the loop
closes into the spinning limit cycle the campaigns found.

The fix adds to the body-lateral velocity of the hand point a term that restores negative
rate feedback, growing with speed like the destabilising one:
``kappa u dz(r - r_d)``, where ``r_d`` is the reference's turn rate (from ``eta_d'`` and
``eta_d''``, Assumption 3) and ``dz(x) = x - r0 tanh(x / r0)`` a smooth dead band: near the
reference (``|r - r_d| << r0``) the term vanishes like ``(r - r_d)^3`` and the printed law is
unchanged; in a spin it is ``kappa u (r - r_d)``. In the backstepping it is a nonlinear damping
term of the virtual control (22) (Krstic, Kanellakopoulos and Kokotovic, *Nonlinear and Adaptive
Control Design*, 1995, sec. 2.5): ``alpha <- alpha - kappa u dz(r - r_d) R(psi) e_y``, written
here on the measured side.

Written once against :class:`auv_ftc_ros.core.ops.Ops`: floats for one run (the default), arrays
for the batch engine.
"""

from __future__ import annotations

from typing import Any

from auv_ftc_ros.core.ops import SCALAR, Ops


def reference_turn_rate(vel: Any, acc: Any, ops: Ops = SCALAR) -> Any:
    """``d/dt atan2(y_d', x_d')``: the turn rate of the reference (rad/s), 0 when it is at rest."""
    v2 = vel[0] * vel[0] + vel[1] * vel[1]
    moving = v2 > 1e-12
    return ops.where(moving, (vel[0] * acc[1] - vel[1] * acc[0]) / ops.where(moving, v2, 1.0), 0.0)


def lateral_damping(u: Any, r: Any, r_ref: Any, gain: Any, deadband: Any, ops: Ops = SCALAR) -> Any:
    """``gain u dz(r - r_ref)`` (m/s), the term added to the body-lateral hand-point velocity.

    ``gain`` is ``kappa`` (s); ``deadband`` is ``r0`` (rad/s, > 0). 0 where ``gain`` is 0.
    """
    dr = r - r_ref
    return ops.where(gain == 0.0, 0.0, gain * u * (dr - deadband * ops.tanh(dr / deadband)))
