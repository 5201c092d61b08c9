"""The paper's practical fixed-time adaptive NN fault-tolerant controller, eqs. (19)-(29).

Read with the project's account of the paper's typos (``docs/paper-corrections.md``) and
``docs/controller.md``:

- powers of vectors are element-wise;
- (25) and (28) are implemented per channel in the body frame, ``e = R^T s2``, ``b = R^T beta``:
  ``mu_i = -e_i xi_i^2 b_i^2 / sqrt(xi_i^2 e_i^2 b_i^2 + iota)`` (25) and
  ``xi_i' = H_i (b_i e_i - Xi1_i xi_i - Xi2_i xi_i^3)`` (28);
- the NN input (the paper's fraktur S) is not printed; it is an option here.

Two variants share this code and differ only in :class:`FxtnnOptions` (``paper`` / ``practical``
presets); every practical change is a separate switch so its effect can be shown alone. The law
is written once against :class:`auv_ftc_ros.core.ops.Ops` and serves one run and a batch.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any, NamedTuple

import numpy as np

from auv_ftc_ros.core.adaptation import INTEGRATORS, CubicLeakLaw
from auv_ftc_ros.core.batch.controllers import LawBatch
from auv_ftc_ros.core.batch.stacking import shared, stacked
from auv_ftc_ros.core.controllers.base import ControlOutput, Pair, channel_pair
from auv_ftc_ros.core.ops import SCALAR, Ops, array_ops
from auv_ftc_ros.core.rbf import RBFBasis
from auv_ftc_ros.core.trajectories import RefSample
from auv_ftc_ros.core.yaw_damping import lateral_damping, reference_turn_rate
from auv_msgs_py.errors import SimulationDiverged
from auv_msgs_py.params import param
from auv_msgs_py.state import hand_point

GAIN_SCALINGS = ("none", "output", "estimate")
NN_INPUTS = ("raw_velocity", "ref_velocity", "velocity")
VARIANTS = ("paper", "practical")


@dataclass(frozen=True)
class FxtnnGains:
    """Design parameters, Section IV values. Pairs are the diagonals of the paper's matrices."""

    k11: tuple[float, float] = param((2.0, 2.0), "k11 diagonal (22)")
    k12: tuple[float, float] = param((0.3, 0.3), "k12 diagonal (22); condition (50): > 0.25")
    k21: tuple[float, float] = param((6.0, 2.0), "k21 diagonal (26)")
    k22: tuple[float, float] = param((0.6, 0.6), "k22 diagonal (26); condition (51): > 0.5")
    aleph: float = param(0.2, "tanh width aleph (26), (29)")
    l: float = param(0.12, "hand-position offset l (m), eq. (8)")
    iota: float = param(3.0, "smoothing constant iota (22), (25), (26)")
    gamma: float = param(
        120.0, "NN adaptation gain Gamma (27)"
    )  # Gamma = 120 I (64 nodes per channel), (27)
    sigma1: float = param(0.005, "sigma1 leak (27)")
    sigma2: float = param(0.005, "sigma2 cubic leak (27)")
    phi: tuple[float, float] = param((20.0, 20.0), "Phi diagonal (29)")
    theta1: float = param(0.01, "vartheta1 leak (29)")
    theta2: float = param(0.005, "vartheta2 cubic leak (29)")
    h: tuple[float, float] = param((18.0, 18.0), "H diagonal (28)")
    xi1: float = param(0.02, "Xi1 leak (28)")
    xi2: float = param(0.1, "Xi2 cubic leak (28)")
    nodes: int = param(64, "RBF nodes per channel (structural)", read_only=True)

    def __post_init__(self) -> None:
        validate_gains(self)


def validate_gains(g: FxtnnGains) -> None:
    """Refuse gains that break the design: positivity and conditions (50)-(51).

    Raises:
        ValueError: naming the parameter and the condition.

    """
    for f in fields(g):
        val = np.asarray(getattr(g, f.name), dtype=float)
        if not np.all(np.isfinite(val)):
            raise ValueError(f"controller gain {f.name} must be finite, got {val.tolist()}")
        if np.any(val <= 0.0):
            raise ValueError(f"controller gain {f.name} must be > 0, got {val.tolist()}")
    if min(g.k12) <= 0.25:
        raise ValueError(f"k12 violates condition (50): lambda_min(k12) = {min(g.k12)} <= 0.25")
    if min(g.k22) <= 0.5:
        raise ValueError(f"k22 violates condition (51): lambda_min(k22) = {min(g.k22)} <= 0.5")


@dataclass(frozen=True)
class FxtnnOptions:
    """Implementation choices; the ``practical`` preset turns on the documented fixes.

    Attributes:
        gain_scaling: how the nominal inverse control gain ``xi0 = diag(m11, m33 / l)`` enters.
            ``none``: (25) and (28) as printed, ``xi`` is the full inverse gain. ``output``:
            ``mu = xi0 * (25)``, so (28) estimates the dimensionless ratio of the true to the
            nominal inverse gain and its leakage ``Xi1, Xi2`` acts on an O(1) quantity.
            ``estimate``: ``xi = xi0 * theta`` inside (25); (25) then acts as a relay on ``e``
            (its smoothing ``iota`` is negligible against ``xi0 e b``) and chatters.
        m11_nominal, m33_nominal: the designer's nominal inertia (kg, kg m^2).
        mu_max: bound on the command ``|mu_i|`` (N, N m); 0 means unbounded, the printed law.
        integrator: ``euler`` (as printed, explicit) or ``implicit`` for (27)-(29).
        nn_input: ``raw_velocity`` (``eta2`` in m/s, unnormalised), ``ref_velocity``
            (``eta_d' / V``) or ``velocity`` (``eta2 / V``), ``V`` the reference's top speed.
        nn_width: RBF width ``b`` of (7b) on the ``[-1, 1]^2`` grid of centres.
        alpha_bound: bound on the feedback part of the virtual control (22), m/s; applied as
            a smooth radial saturation ``a / sqrt(1 + |a|^2 / bound^2)``; 0: unbounded, as printed.
        xi_init: initial ``theta`` (or ``xi``); ``w`` and ``h`` start at zero.
        yaw_damping: ``kappa`` (s) of the yaw-rate damping beyond a dead band added to the
            body-lateral hand-point velocity (:mod:`auv_ftc_ros.core.yaw_damping`); 0: off, as
            printed.
        yaw_damping_deadband: its dead band ``r0`` (rad/s) around the reference's turn rate.

    """

    gain_scaling: str = param(
        "none", "none | output | estimate (docs/controller.md, section 4)", choices=GAIN_SCALINGS
    )
    m11_nominal: float = param(200.0, "nominal m11 for the gain scaling (kg)")
    m33_nominal: float = param(80.0, "nominal m33 for the gain scaling (kg m^2)")
    mu_max: tuple[float, float] = param((0.0, 0.0), "bound on |mu| per channel; 0 = unbounded")
    integrator: str = param("euler", "euler | implicit, for (27)-(29)", choices=INTEGRATORS)
    nn_input: str = param(
        "raw_velocity", "raw_velocity | ref_velocity | velocity", choices=NN_INPUTS
    )
    nn_width: float = param(0.5, "RBF width b of (7b)")
    alpha_bound: float = param(0.0, "bound on the feedback velocity of (22) (m/s); 0 = unbounded")
    xi_init: float = param(1.0, "initial xi (or theta)")
    yaw_damping: float = param(
        0.0,
        "kappa (s) of the yaw-rate damping beyond the dead band (docs/controller.md, "
        "sec. 8); 0 = off, as printed",
    )
    yaw_damping_deadband: float = param(
        0.5, "its dead band r0 around the reference's turn rate (rad/s)"
    )

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        if self.gain_scaling not in GAIN_SCALINGS:
            raise ValueError(
                f"gain_scaling must be one of {GAIN_SCALINGS}, got {self.gain_scaling!r}"
            )
        if self.nn_input not in NN_INPUTS:
            raise ValueError(f"nn_input must be one of {NN_INPUTS}, got {self.nn_input!r}")
        if len(self.mu_max) != 2 or not min(self.mu_max) >= 0.0:
            raise ValueError(f"mu_max must be two values >= 0 (0: unbounded), got {self.mu_max!r}")
        if not self.alpha_bound >= 0.0:
            raise ValueError(f"alpha_bound must be >= 0 (0: unbounded), got {self.alpha_bound!r}")
        for name in ("m11_nominal", "m33_nominal", "nn_width"):
            v = getattr(self, name)
            if not (v > 0.0 and math.isfinite(v)):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        if not math.isfinite(self.xi_init):
            raise ValueError(f"xi_init must be finite, got {self.xi_init!r}")
        if not (self.yaw_damping >= 0.0 and math.isfinite(self.yaw_damping)):
            raise ValueError(f"yaw_damping must be finite and >= 0, got {self.yaw_damping!r}")
        if not (self.yaw_damping_deadband > 0.0 and math.isfinite(self.yaw_damping_deadband)):
            raise ValueError(
                f"yaw_damping_deadband must be finite and > 0, got {self.yaw_damping_deadband!r}"
            )


PRESETS: dict[str, FxtnnOptions] = {
    "paper": FxtnnOptions(),
    "practical": FxtnnOptions(
        gain_scaling="output",
        mu_max=(2000.0, 1500.0),
        integrator="implicit",
        nn_input="ref_velocity",
        nn_width=0.7,
        alpha_bound=3.9,
        yaw_damping=1.0,
    ),
}


def options_for(variant: str, **overrides: Any) -> FxtnnOptions:
    """The preset of ``variant`` with some options replaced."""
    if variant not in PRESETS:
        raise ValueError(f"unknown variant {variant!r}; expected one of {VARIANTS}")
    return replace(PRESETS[variant], **overrides)


class FxtnnConstants(NamedTuple):
    """The per-sample constants of (19)-(29), from the gains and options (floats in one run,
    ``(n,)`` arrays in a batch).
    """

    l: Any  # hand-point offset, (8)
    iota: Any  # smoothing of (25)
    iota2: Any  # iota^2, smoothing of (22), (26)
    inv_aleph: Any  # 1 / aleph, the tanh width of (26), (29)
    inv_bound2: Any  # 1 / alpha_bound^2 (0: unbounded), the practical bound on (22)
    k11: Pair
    k12: Pair
    k21: Pair
    k22: Pair
    xi_mult: Pair  # xi_hat = xi_mult * xi inside (25) ('estimate' scaling)
    scale: Pair  # mu = scale * (25) ('output' scaling)
    mu_max: Pair  # the command bound (inf: unbounded)
    damp: Any  # yaw-damping kappa (0: off)
    band: Any  # its dead band r0


@dataclass
class FxtnnController:
    """Eqs. (19)-(29) with the RBF network of (7), written once against ``ops``: floats for one
    run (the default), arrays over the runs for the batch engine (:meth:`batch_form`).

    Args:
        gains: design parameters (Section IV by default).
        options: implementation choices (see :class:`FxtnnOptions`).
        control_period: ``Ts`` (s), the step of the adaptive-law integrator.
        ref_speed: ``V`` normalising the NN input (m/s).
        ops: the operations to compute with (:mod:`auv_ftc_ros.core.ops`).

    """

    gains: FxtnnGains = field(default_factory=FxtnnGains)
    options: FxtnnOptions = field(default_factory=FxtnnOptions)
    control_period: float = 0.01
    ref_speed: Any = 1.0
    name: str = "fxtnn"
    ops: Ops = field(default=SCALAR, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (self.control_period > 0.0 and self.ops.all(self.ref_speed > 0.0)):
            raise ValueError("control_period and ref_speed must be > 0")
        self.basis = RBFBasis(self.gains.nodes, 2, self.options.nn_width)
        self.reset()

    def reset(self) -> None:
        """Initial estimates: ``w = 0``, ``h = 0``, ``xi`` (or ``theta``) ``= xi_init``."""
        ops, xi_init = self.ops, self.options.xi_init
        self.w = ops.zeros(2, self.gains.nodes)  # omega_1^T, omega_2^T of (27); updated in place
        self.h = [ops.zeros(), ops.zeros()]
        self.xi = [xi_init + ops.zeros(), xi_init + ops.zeros()]
        self._cache()

    def retune(self, other: FxtnnController) -> None:
        """Adopt ``other``'s gains and options mid-run, keeping the adaptive estimates.

        Raises:
            ValueError: if the number of nodes would change (the weights have that shape).

        """
        if other.gains.nodes != self.gains.nodes:
            raise ValueError("the number of RBF nodes cannot change during a run")
        self.gains, self.options = other.gains, other.options
        self.basis = RBFBasis(other.gains.nodes, 2, other.options.nn_width)
        self._cache()

    def _cache(self) -> None:
        """The per-sample constants, and the adaptive laws."""
        g, o, ops = self.gains, self.options, self.ops
        one = (1.0, 1.0)
        xi0 = (o.m11_nominal, o.m33_nominal / g.l) if o.gain_scaling != "none" else one
        # (25) uses xi_hat = xi_mult * xi and mu = scale * (...): 'estimate' scales inside
        # (xi_hat = xi0 theta), 'output' outside (mu = xi0 * (25)), 'none' not at all
        bound = o.alpha_bound
        mu_max = channel_pair(o.mu_max, "mu_max", ops)
        self._k = k = FxtnnConstants(
            l=g.l,
            iota=g.iota,
            iota2=g.iota * g.iota,
            inv_aleph=1.0 / g.aleph,
            inv_bound2=ops.where(bound > 0.0, 1.0 / ops.where(bound > 0.0, bound, 1.0) ** 2, 0.0),
            k11=channel_pair(g.k11, "k11", ops),
            k12=channel_pair(g.k12, "k12", ops),
            k21=channel_pair(g.k21, "k21", ops),
            k22=channel_pair(g.k22, "k22", ops),
            xi_mult=xi0 if o.gain_scaling == "estimate" else one,
            scale=one if o.gain_scaling == "estimate" else xi0,
            mu_max=(
                ops.where(mu_max[0] > 0.0, mu_max[0], math.inf),
                ops.where(mu_max[1] > 0.0, mu_max[1], math.inf),
            ),
            damp=o.yaw_damping,
            band=o.yaw_damping_deadband,
        )
        # the practical terms are computed where any run has them (in the others they are 0)
        self._damped, self._bounded = ops.any(k.damp > 0.0), ops.any(k.inv_bound2 > 0.0)
        ts, meth = self.control_period, o.integrator
        self._w_law = CubicLeakLaw(g.gamma, g.sigma1, g.sigma2, ts, meth, ops)  # (27)
        h_gain, phi_gain = channel_pair(g.h, "h", ops), channel_pair(g.phi, "phi", ops)
        self._xi_laws = [CubicLeakLaw(hg, g.xi1, g.xi2, ts, meth, ops) for hg in h_gain]  # (28)
        self._h_laws = [
            CubicLeakLaw(pg, g.theta1, g.theta2, ts, meth, ops) for pg in phi_gain
        ]  # (29)
        self._scratch = np.empty_like(self.w)
        self._w_rows = (self.w[..., 0, :], self.w[..., 1, :])  # views (w is updated in place)

    def _nn_input(self, eta2: Pair, ref: RefSample) -> Pair:
        kind = self.options.nn_input
        if kind == "ref_velocity":
            return (ref.vel[0] / self.ref_speed, ref.vel[1] / self.ref_speed)
        if kind == "velocity":
            return (eta2[0] / self.ref_speed, eta2[1] / self.ref_speed)
        return eta2

    def compute(self, t: float, state: Sequence[Any], ref: RefSample) -> ControlOutput:
        """One sample of (19)-(26), then one step of (27)-(29).

        Written out per channel (suffix ``x, y`` world frame, ``u, r`` body channels): in one
        run on Python floats (numpy's call overhead on length-2 arrays is larger than the
        arithmetic, and this runs at every control sample), in a batch on arrays over the runs.

        Raises:
            SimulationDiverged: in one run, when the command is not finite (a batch marks the
                run instead: :meth:`batch_form`).

        """
        k, ops = self._k, self.ops
        sqrt, tanh = ops.sqrt, ops.tanh
        l, iota, iota2, inv_aleph = k.l, k.iota, k.iota2, k.inv_aleph
        x, y, psi, u, v, r = state.tolist() if isinstance(state, np.ndarray) else state
        c, s = ops.cos(psi), ops.sin(psi)
        vl = v + l * r
        if self._damped:  # practical: yaw-rate damping beyond the dead band
            vl += lateral_damping(
                u, r, reference_turn_rate(ref.vel, ref.acc, ops), k.damp, k.band, ops
            )
        eta2 = (u * c - vl * s, u * s + vl * c)  # eta1' = R [u, v + l r]
        (px, py), (vx, vy) = ref.pos, ref.vel

        (k11x, k11y), (k12x, k12y) = k.k11, k.k12
        x1, y1 = hand_point(x, y, c, s, l)  # (8)
        s1x, s1y = x1 - px, y1 - py  # (19)
        n1 = sqrt(s1x * s1x + s1y * s1y + iota2)
        fbx = -k11x * s1x / n1 - k12x * s1x * s1x * s1x  # (22)
        fby = -k11y * s1y / n1 - k12y * s1y * s1y * s1y
        if self._bounded:  # practical: smooth radial bound on the feedback part
            shrink = sqrt(1.0 + (fbx * fbx + fby * fby) * k.inv_bound2)
            fbx, fby = fbx / shrink, fby / shrink
        ax, ay = fbx + vx, fby + vy
        s2x, s2y = eta2[0] - ax, eta2[1] - ay  # (20)

        phi = self.basis(self._nn_input(eta2, ref))  # (7b)
        nn = ops.matvec(self.w, phi)
        nnx, nny = (nn[:, 0], nn[:, 1]) if ops.batch else nn.tolist()  # one run: floats
        hx, hy = self.h
        thx, thy = tanh(s2x * inv_aleph), tanh(s2y * inv_aleph)
        n2 = sqrt(s2x * s2x + s2y * s2y + iota2)
        (k21x, k21y), (k22x, k22y) = k.k21, k.k22
        betax = k21x * s2x / n2 + k22x * s2x * s2x * s2x + nnx + hx * thx  # (26)
        betay = k21y * s2y / n2 + k22y * s2y * s2y * s2y + nny + hy * thy

        # (25) per channel in the body frame: e = R^T s2, b = R^T beta (errata)
        eu, er = c * s2x + s * s2y, -s * s2x + c * s2y
        bu, br = c * betax + s * betay, -s * betax + c * betay
        xi_u, xi_r = self.xi
        (mult_u, mult_r), (scale_u, scale_r) = k.xi_mult, k.scale
        xh_u, xh_r = mult_u * xi_u, mult_r * xi_r
        z = xh_u * eu * bu
        mu_u = -scale_u * eu * xh_u * xh_u * bu * bu / sqrt(z * z + iota)
        z = xh_r * er * br
        mu_r = -scale_r * er * xh_r * xh_r * br * br / sqrt(z * z + iota)
        # the bound (practical); a non-finite command passes through to the check below
        mu_u, mu_r = ops.saturate(mu_u, k.mu_max[0]), ops.saturate(mu_r, k.mu_max[1])

        internals = {
            "s1": (s1x, s1y),
            "s2": (s2x, s2y),
            "alpha": (ax, ay),
            "beta": (betax, betay),
            "xi_hat": (xh_u, xh_r),
            "h_hat": (hx, hy),
            "w_norm": (ops.norm(self._w_rows[0]), ops.norm(self._w_rows[1])),
        }
        if not ops.batch and not (math.isfinite(mu_u) and math.isfinite(mu_r)):
            raise SimulationDiverged(t, self.divergence_reason(internals))

        self._w_law.step_outer(self.w, (s2x, s2y), phi, self._scratch)  # (27)
        xi_law, h_law = self._xi_laws, self._h_laws
        self.xi = [xi_law[0].step(xi_u, bu * eu), xi_law[1].step(xi_r, br * er)]  # (28)
        self.h = [h_law[0].step(hx, thx * s2x), h_law[1].step(hy, thy * s2y)]  # (29)
        return ControlOutput((mu_u, mu_r), internals)

    def divergence_reason(self, internals: Mapping[str, tuple[float, ...]]) -> str:
        """Why the command is not finite (:func:`divergence_message`)."""
        return divergence_message(internals, self.options.integrator)

    @staticmethod
    def batch_form(ctls: Sequence[FxtnnController]) -> LawBatch:
        """The same law on arrays over the runs of ``ctls`` (one instance, gains and options
        stacked: their strings and the number of nodes shared).
        """
        n = len(ctls)
        law = FxtnnController(
            stacked([c.gains for c in ctls]),
            stacked([c.options for c in ctls]),
            shared((c.control_period for c in ctls), "the control period"),
            np.array([c.ref_speed for c in ctls], dtype=float),
            ops=array_ops(n),
        )
        return LawBatch(law, n, "fxtnn", law.divergence_reason)


def divergence_message(internals: Mapping[str, tuple[float, ...]], integrator: str) -> str:
    """Why the command is not finite: which internals are not, and their sizes."""
    bad = [k for k, v in internals.items() if not all(math.isfinite(q) for q in v)]
    sizes = ", ".join(
        f"|{k}|={math.hypot(*internals[k]):.3g}" for k in ("s1", "s2", "beta", "xi_hat", "h_hat")
    )
    return (
        f"controller output mu is non-finite (non-finite internals: {bad or 'none'}; {sizes}); "
        f"the adaptive estimates grew without bound under the '{integrator}' integrator"
    )
