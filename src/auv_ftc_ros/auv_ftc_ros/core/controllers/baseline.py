"""Baseline for comparison: conventional adaptive-NN backstepping with linear gains.

The paper compares against its reference [56], which the text does not identify. This is the
textbook scheme such papers improve on (Ge and Wang; Wang et al.), on the same hand-position
output (8):

- ``alpha = sat(-K1 s1) + eta_d'``, ``s2 = eta2 - alpha`` (``sat`` the same smooth bound on the
  feedback velocity as the practical fxtnn variant, so the start is comparable), with the same
  yaw-rate damping beyond a dead band in ``eta2`` (``yaw_damping``; without it the baseline has
  a yaw limit cycle on the paper scenario itself, docs/controller.md);
- ``mu = -xi0 R^T (K2 s2 + w^T phi)``, certainty equivalence with the nominal inverse control
  gain ``xi0 = diag(m11, m33 / l)`` and no fault, dead-zone or quantizer compensation;
- ``w' = Gamma (phi s2^T - sigma w)`` (sigma-modification), integrated implicitly;
- run with a static logarithmic quantizer (the CLI selects it for this controller).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from auv_ftc_ros.core.adaptation import CubicLeakLaw
from auv_ftc_ros.core.batch.controllers import LawBatch
from auv_ftc_ros.core.batch.stacking import shared, stacked
from auv_ftc_ros.core.controllers.base import ControlOutput, channel_pair
from auv_ftc_ros.core.ops import SCALAR, Ops, array_ops
from auv_ftc_ros.core.rbf import RBFBasis
from auv_ftc_ros.core.trajectories import RefSample
from auv_ftc_ros.core.yaw_damping import lateral_damping, reference_turn_rate
from auv_msgs_py.errors import SimulationDiverged
from auv_msgs_py.params import param
from auv_msgs_py.state import hand_point


@dataclass(frozen=True)
class BaselineGains:
    """Linear backstepping gains and the sigma-modified NN law."""

    k1: tuple[float, float] = param((0.5, 0.5), "K1 diagonal: position feedback of alpha")
    k2: tuple[float, float] = param((2.0, 2.0), "K2 diagonal: velocity-error feedback of mu")
    gamma: float = param(
        5.0, "NN adaptation gain Gamma"
    )  # 1/s; 20 let the NN learn the spin on slow paths (controller.md sec. 6)
    sigma: float = param(0.05, "sigma-modification leak")
    l: float = param(0.12, "hand-position offset l (m), eq. (8)")
    nodes: int = param(64, "RBF nodes per channel (structural)", read_only=True)
    nn_width: float = param(0.5, "RBF width")
    m11_nominal: float = param(200.0, "nominal m11 of the inverse gain (kg)")
    m33_nominal: float = param(80.0, "nominal m33 of the inverse gain (kg m^2)")
    mu_max: tuple[float, float] = param((2000.0, 1500.0), "bound on |mu| per channel (N, N m)")
    alpha_bound: float = param(
        3.9, "bound on the feedback velocity of alpha (m/s)"
    )  # m/s, same smooth bound on the feedback velocity as fxtnn/practical
    yaw_damping: float = param(
        1.0, "kappa (s) of the yaw-rate damping beyond the dead band; 0 = off"
    )  # s, the practical variant's yaw-rate damping (yaw_damping.py)
    yaw_damping_deadband: float = param(
        0.5, "its dead band r0 around the reference's turn rate (rad/s)"
    )  # rad/s

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "mu_max"):
            if np.any(np.asarray(getattr(self, name), dtype=float) <= 0.0):
                raise ValueError(f"baseline {name} must be > 0")
        if not (self.yaw_damping >= 0.0 and math.isfinite(self.yaw_damping)):
            raise ValueError(
                f"baseline yaw_damping must be finite and >= 0, got {self.yaw_damping}"
            )
        for name in (
            "gamma",
            "sigma",
            "l",
            "nn_width",
            "m11_nominal",
            "m33_nominal",
            "alpha_bound",
            "yaw_damping_deadband",
        ):
            v = getattr(self, name)
            if not (v > 0.0 and math.isfinite(v)):
                raise ValueError(f"baseline {name} must be finite and > 0, got {v!r}")


@dataclass
class BaselineController:
    """Conventional adaptive-NN backstepping (see module docstring), written once against
    ``ops``: floats for one run (the default), arrays over the runs for the batch engine.
    """

    gains: BaselineGains = field(default_factory=BaselineGains)
    control_period: float = 0.01
    ref_speed: Any = 1.0
    name: str = "baseline"
    ops: Ops = field(default=SCALAR, repr=False, compare=False)

    def __post_init__(self) -> None:
        self._set_gains(self.gains)
        self.reset()

    def retune(self, other: BaselineController) -> None:
        """Adopt ``other``'s gains mid-run, keeping the NN weights (same number of nodes)."""
        if other.gains.nodes != self.gains.nodes:
            raise ValueError("the number of RBF nodes cannot change during a run")
        self._set_gains(other.gains)

    def _set_gains(self, gains: BaselineGains) -> None:
        self.gains = g = gains
        ops = self.ops
        self.basis = RBFBasis(g.nodes, 2, g.nn_width)
        self._k1, self._k2 = channel_pair(g.k1, "k1", ops), channel_pair(g.k2, "k2", ops)
        self._xi0 = (g.m11_nominal, g.m33_nominal / g.l)
        self._mu_max = channel_pair(g.mu_max, "mu_max", ops)
        self._w_law = CubicLeakLaw(g.gamma, g.sigma, 0.0, self.control_period, "implicit", ops)

    def reset(self) -> None:
        """Zero NN weights."""
        self.w = self.ops.zeros(2, self.gains.nodes)  # updated in place
        self._scratch = np.empty_like(self.w)

    def compute(self, t: float, state: Sequence[Any], ref: RefSample) -> ControlOutput:
        """Backstepping command, then one sigma-modification step of the NN weights.

        Raises:
            SimulationDiverged: in one run, when the command is not finite (a batch marks the
                run instead).

        """
        g, ops = self.gains, self.ops
        x, y, psi, u, v, r = state.tolist() if isinstance(state, np.ndarray) else state
        c, s = ops.cos(psi), ops.sin(psi)
        vl = v + g.l * r
        if ops.any(g.yaw_damping > 0.0):
            r_ref = reference_turn_rate(ref.vel, ref.acc, ops)
            vl += lateral_damping(u, r, r_ref, g.yaw_damping, g.yaw_damping_deadband, ops)
        eta2 = (u * c - vl * s, u * s + vl * c)
        x1, y1 = hand_point(x, y, c, s, g.l)  # (8)
        s1 = (x1 - ref.pos[0], y1 - ref.pos[1])
        fb = (-self._k1[0] * s1[0], -self._k1[1] * s1[1])
        shrink = ops.sqrt(1.0 + (fb[0] * fb[0] + fb[1] * fb[1]) / g.alpha_bound**2)
        alpha = (fb[0] / shrink + ref.vel[0], fb[1] / shrink + ref.vel[1])
        s2 = (eta2[0] - alpha[0], eta2[1] - alpha[1])
        phi = self.basis((ref.vel[0] / self.ref_speed, ref.vel[1] / self.ref_speed))
        nn = ops.matvec(self.w, phi)
        nn = (nn[:, 0], nn[:, 1]) if ops.batch else nn.tolist()
        beta = (self._k2[0] * s2[0] + nn[0], self._k2[1] * s2[1] + nn[1])
        b = (c * beta[0] + s * beta[1], -s * beta[0] + c * beta[1])
        mu = (
            ops.saturate(-self._xi0[0] * b[0], self._mu_max[0]),
            ops.saturate(-self._xi0[1] * b[1], self._mu_max[1]),
        )
        if not ops.batch and not (math.isfinite(mu[0]) and math.isfinite(mu[1])):
            raise SimulationDiverged(t, "baseline controller output mu is non-finite")
        internals = {"s1": s1, "s2": s2, "alpha": alpha, "beta": beta}
        self._w_law.step_outer(self.w, s2, phi, self._scratch)
        return ControlOutput((mu[0], mu[1]), internals)

    @staticmethod
    def batch_form(ctls: Sequence[BaselineController]) -> LawBatch:
        """The same law on arrays over the runs of ``ctls`` (gains stacked)."""
        n = len(ctls)
        law = BaselineController(
            stacked([c.gains for c in ctls]),
            shared((c.control_period for c in ctls), "the control period"),
            np.array([c.ref_speed for c in ctls], dtype=float),
            ops=array_ops(n),
        )
        return LawBatch(law, n, "baseline controller", None)
