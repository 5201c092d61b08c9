"""``hand_pd``: the scored hand point p1 = p + l (cos psi, sin psi) of eq. (8) driven like a
double integrator. Its acceleration is ``R(psi) (F + G tau)`` (eq. (9), nominal ``F``, ``G =
diag(1/m11, l/m33)``), so with the nominal hull the law asks for

    a = acc_d - kp * width * tanh((p1 - pos_d) / width) - kd * (p1' - vel_d)

and inverts it: ``tau = G^-1 (R^T a - F)``, bounded by ``mu_max``. A yaw-rate damping term keeps
the unactuated heading from spinning up (the zero dynamics of a hand point close to the centre).
Written once against ``ops``: the same code runs one run and a campaign chunk.
"""

from __future__ import annotations

from dataclasses import dataclass

from auv_ftc_ros.api import (
    ControllerContext,
    ControllerPlugin,
    ControlOutput,
    Ops,
    RefSample,
    State,
    gain,
)


@dataclass(frozen=True)
class HandPdGains:
    """The law's gains; each becomes the parameter ``hand_pd.NAME``."""

    kp: float = gain(4.0, "position gain", unit="1/s^2", lo=0.0, hi=100.0)
    kd: float = gain(4.0, "velocity gain", unit="1/s", lo=0.0, hi=100.0)
    width: float = gain(
        2.0, "position error beyond which the pull stops growing", unit="m", lo=1e-3, hi=1e3
    )
    yaw_damping: float = gain(20.0, "yaw-rate damping", unit="N m s/rad", lo=0.0, hi=1e4)
    mu_max: tuple[float, float] = gain(
        (2000.0, 1500.0), "command bound", unit="N, N m", lo=0.0, hi=1e5
    )


class HandPdLaw:
    """The law (see the module docstring); stateless, so reset and retune are trivial."""

    def __init__(self, gains: HandPdGains, context: ControllerContext, ops: Ops) -> None:
        self.gains, self.context, self.ops = gains, context, ops

    def reset(self) -> None:
        """No state."""

    def retune(self, gains: HandPdGains) -> None:
        """New gains from the next sample on."""
        self.gains = gains

    def compute(self, t: float, state: State, ref: RefSample) -> ControlOutput:
        """The command of this sample."""
        g, ops, m, l = self.gains, self.ops, self.context.nominal, self.context.hand_offset
        x, y, psi, u, v, r = state
        pos, vel, acc = ref
        c, s = ops.cos(psi), ops.sin(psi)
        w = v + l * r  # the hand point's body-frame sideways speed
        ex, ey = x + l * c - pos[0], y + l * s - pos[1]
        dx, dy = u * c - w * s - vel[0], u * s + w * c - vel[1]
        ax = acc[0] - g.kp * g.width * ops.tanh(ex / g.width) - g.kd * dx
        ay = acc[1] - g.kp * g.width * ops.tanh(ey / g.width) - g.kd * dy
        bu, bw = c * ax + s * ay, -s * ax + c * ay  # R^T a
        f1 = ((m.m22 - m.m11) / m.m11) * v * r - (m.d11 / m.m11) * u - l * r * r
        f2 = (
            ((m.m22 - m.m11) / m.m22) * u * r
            - (m.d22 / m.m22) * v
            + (l / m.m33) * ((m.m11 - m.m22) * u * v - m.d33 * r)
        )
        tau_u = m.m11 * (bu - f1)
        tau_r = (m.m33 / l) * (bw - f2) - g.yaw_damping * r
        mu = (ops.saturate(tau_u, g.mu_max[0]), ops.saturate(tau_r, g.mu_max[1]))
        return ControlOutput(mu, {"s1": (ex, ey), "hand_accel": (ax, ay)})


PLUGIN = ControllerPlugin(
    "hand_pd", HandPdGains, HandPdLaw, description="hand-point linearisation with PD (example)"
)
