"""The paper's practical fixed-time adaptive NN fault-tolerant controller, eqs. (19)-(29).

Read with the errata (``../shared/docs/paper-errata.md``) and ``docs/controller.md``:

- powers of vectors are element-wise;
- (25) and (28) are implemented per channel in the body frame, ``e = R^T s2``, ``b = R^T beta``:
  ``mu_i = -e_i xi_i^2 b_i^2 / sqrt(xi_i^2 e_i^2 b_i^2 + iota)`` (25) and
  ``xi_i' = H_i (b_i e_i - Xi1_i xi_i - Xi2_i xi_i^3)`` (28);
- the NN input (the paper's fraktur S) is not printed; it is an option here.

Two variants share this code and differ only in :class:`FxtnnOptions` (``paper`` / ``practical``
presets); every practical change is a separate switch so its effect can be shown alone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace

import numpy as np

from auv_ftc_ros.core.adaptation import INTEGRATORS, step_cubic_leak, step_cubic_leak_scalar
from auv_ftc_ros.core.controllers.base import ControlOutput, vector2
from auv_ftc_ros.core.rbf import RBFBasis
from auv_ftc_ros.core.trajectories import RefSample
from auv_plant_sim.simulator import SimulationDiverged

GAIN_SCALINGS = ("none", "output", "estimate")
NN_INPUTS = ("raw_velocity", "ref_velocity", "velocity")
VARIANTS = ("paper", "practical")


@dataclass(frozen=True)
class FxtnnGains:
    """Design parameters, Section IV values. Pairs are the diagonals of the paper's matrices."""

    k11: tuple[float, float] = (2.0, 2.0)
    k12: tuple[float, float] = (0.3, 0.3)
    k21: tuple[float, float] = (6.0, 2.0)
    k22: tuple[float, float] = (0.6, 0.6)
    aleph: float = 0.2  # tanh width in (26), (29)
    l: float = 0.12  # hand-position offset, eq. (8)
    iota: float = 3.0  # smoothing constant in (22), (25), (26)
    gamma: float = 120.0  # Gamma = 120 I (64 nodes per channel), (27)
    sigma1: float = 0.005
    sigma2: float = 0.005
    phi: tuple[float, float] = (20.0, 20.0)  # Phi, (29)
    theta1: float = 0.01  # vartheta_1
    theta2: float = 0.005  # vartheta_2
    h: tuple[float, float] = (18.0, 18.0)  # H, (28)
    xi1: float = 0.02  # Xi_1
    xi2: float = 0.1  # Xi_2
    nodes: int = 64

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
        xi0_init: initial ``theta`` (or ``xi``); ``w`` and ``h`` start at zero.

    """

    gain_scaling: str = "none"
    m11_nominal: float = 200.0
    m33_nominal: float = 80.0
    mu_max: tuple[float, float] = (0.0, 0.0)
    integrator: str = "euler"
    nn_input: str = "raw_velocity"
    nn_width: float = 0.5
    alpha_bound: float = 0.0
    xi_init: float = 1.0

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


PRESETS: dict[str, FxtnnOptions] = {
    "paper": FxtnnOptions(),
    "practical": FxtnnOptions(
        gain_scaling="output",
        mu_max=(2000.0, 1500.0),
        integrator="implicit",
        nn_input="ref_velocity",
        nn_width=0.7,
        alpha_bound=3.9,
    ),
}


def options_for(variant: str, **overrides: object) -> FxtnnOptions:
    """The preset of ``variant`` with some options replaced."""
    if variant not in PRESETS:
        raise ValueError(f"unknown variant {variant!r}; expected one of {VARIANTS}")
    return replace(PRESETS[variant], **overrides)  # type: ignore[arg-type]


@dataclass
class FxtnnController:
    """Eqs. (19)-(29) with the RBF network of (7).

    Args:
        gains: design parameters (Section IV by default).
        options: implementation choices (see :class:`FxtnnOptions`).
        control_period: ``Ts`` (s), the step of the adaptive-law integrator.
        ref_speed: ``V`` normalising the NN input (m/s).

    """

    gains: FxtnnGains = field(default_factory=FxtnnGains)
    options: FxtnnOptions = field(default_factory=FxtnnOptions)
    control_period: float = 0.01
    ref_speed: float = 1.0
    name: str = "fxtnn"

    def __post_init__(self) -> None:
        if not (self.control_period > 0.0 and self.ref_speed > 0.0):
            raise ValueError("control_period and ref_speed must be > 0")
        self.basis = RBFBasis(self.gains.nodes, 2, self.options.nn_width)
        self.reset()

    def reset(self) -> None:
        """Initial estimates: ``w = 0``, ``h = 0``, ``xi`` (or ``theta``) ``= xi_init``."""
        g, o = self.gains, self.options
        self.w = np.zeros((2, g.nodes))  # rows: omega_1^T, omega_2^T of (27)
        self.h = [0.0, 0.0]
        self.xi = [o.xi_init, o.xi_init]
        self._cache()

    def retune(self, gains: FxtnnGains, options: FxtnnOptions) -> None:
        """Change gains and options mid-run, keeping the adaptive estimates (live parameters).

        Raises:
            ValueError: if the number of nodes would change (the weights have that shape).

        """
        if gains.nodes != self.gains.nodes:
            raise ValueError("the number of RBF nodes cannot change during a run")
        self.gains, self.options = gains, options
        self.basis = RBFBasis(gains.nodes, 2, options.nn_width)
        self._cache()

    def _cache(self) -> None:
        """Python-float copies of the gains for the per-sample arithmetic."""
        g, o = self.gains, self.options
        self._k11, self._k12 = vector2(g.k11, "k11").tolist(), vector2(g.k12, "k12").tolist()
        self._k21, self._k22 = vector2(g.k21, "k21").tolist(), vector2(g.k22, "k22").tolist()
        self._phi_gain, self._h_gain = vector2(g.phi, "phi").tolist(), vector2(g.h, "h").tolist()
        self._mu_max = [m if m > 0.0 else math.inf for m in o.mu_max]
        self._xi0 = [o.m11_nominal, o.m33_nominal / g.l] if o.gain_scaling != "none" else [1.0, 1.0]

    def _nn_input(self, eta2: tuple[float, float], ref: RefSample) -> tuple[float, float]:
        kind = self.options.nn_input
        if kind == "ref_velocity":
            return (float(ref.vel[0]) / self.ref_speed, float(ref.vel[1]) / self.ref_speed)
        if kind == "velocity":
            return (eta2[0] / self.ref_speed, eta2[1] / self.ref_speed)
        return eta2

    def compute(self, t: float, state: Sequence[float], ref: RefSample) -> ControlOutput:
        """One sample of (19)-(26), then one step of (27)-(29).

        Two-vectors are handled as Python floats: numpy's call overhead on length-2 arrays is
        larger than the arithmetic, and this runs at every control sample.
        """
        g, o = self.gains, self.options
        x, y, psi, u, v, r = state.tolist() if isinstance(state, np.ndarray) else state
        c, s = math.cos(psi), math.sin(psi)
        iota, iota2 = g.iota, g.iota * g.iota
        k11, k12, k21, k22 = self._k11, self._k12, self._k21, self._k22
        vl = v + g.l * r
        eta2 = (u * c - vl * s, u * s + vl * c)  # eta1' = R [u, v + l r]

        s1 = (x + g.l * c - float(ref.pos[0]), y + g.l * s - float(ref.pos[1]))  # (19), (8)
        n1 = math.sqrt(s1[0] * s1[0] + s1[1] * s1[1] + iota2)
        fb = [-k11[i] * s1[i] / n1 - k12[i] * s1[i] * s1[i] * s1[i] for i in (0, 1)]  # (22)
        if o.alpha_bound > 0.0:
            shrink = math.sqrt(1.0 + (fb[0] * fb[0] + fb[1] * fb[1]) / o.alpha_bound**2)
            fb = [fb[0] / shrink, fb[1] / shrink]
        alpha = (fb[0] + float(ref.vel[0]), fb[1] + float(ref.vel[1]))
        s2 = (eta2[0] - alpha[0], eta2[1] - alpha[1])  # (20)

        phi = self.basis(self._nn_input(eta2, ref))  # (7b)
        nn = (self.w @ phi).tolist()
        th = (math.tanh(s2[0] / g.aleph), math.tanh(s2[1] / g.aleph))
        n2 = math.sqrt(s2[0] * s2[0] + s2[1] * s2[1] + iota2)
        beta = [
            k21[i] * s2[i] / n2 + k22[i] * s2[i] * s2[i] * s2[i] + nn[i] + self.h[i] * th[i]
            for i in (0, 1)
        ]  # (26)

        # (25) per channel in the body frame: e = R^T s2, b = R^T beta (errata)
        e = (c * s2[0] + s * s2[1], -s * s2[0] + c * s2[1])
        b = (c * beta[0] + s * beta[1], -s * beta[0] + c * beta[1])
        xi_hat = [0.0, 0.0]
        mu = [0.0, 0.0]
        for i in (0, 1):
            if o.gain_scaling == "estimate":
                xi_hat[i] = self._xi0[i] * self.xi[i]
                scale = 1.0
            else:  # "none", or "output": mu = xi0 * (25) evaluated with the normalised estimate
                xi_hat[i] = self.xi[i]
                scale = self._xi0[i]
            z = xi_hat[i] * e[i] * b[i]
            m = -scale * e[i] * xi_hat[i] * xi_hat[i] * b[i] * b[i] / math.sqrt(z * z + iota)
            mu[i] = max(-self._mu_max[i], min(self._mu_max[i], m))

        internals = {
            "s1": s1,
            "s2": s2,
            "alpha": alpha,
            "beta": tuple(beta),
            "xi_hat": tuple(xi_hat),
            "h_hat": tuple(self.h),
            "w_norm": tuple(math.sqrt(q) for q in np.einsum("ij,ij->i", self.w, self.w).tolist()),
        }
        if not (math.isfinite(mu[0]) and math.isfinite(mu[1])):
            self._raise_diverged(t, internals)

        ts, meth = self.control_period, o.integrator
        self.w = step_cubic_leak(
            self.w, np.multiply.outer(s2, phi), g.gamma, g.sigma1, g.sigma2, ts, meth
        )  # (27)
        for i in (0, 1):
            self.xi[i] = step_cubic_leak_scalar(
                self.xi[i], b[i] * e[i], self._h_gain[i], g.xi1, g.xi2, ts, meth
            )  # (28)
            self.h[i] = step_cubic_leak_scalar(
                self.h[i], th[i] * s2[i], self._phi_gain[i], g.theta1, g.theta2, ts, meth
            )  # (29)
        return ControlOutput((mu[0], mu[1]), internals)

    def _raise_diverged(self, t: float, internals: dict[str, tuple[float, ...]]) -> None:
        bad = [k for k, v in internals.items() if not all(math.isfinite(q) for q in v)]
        sizes = ", ".join(f"|{k}|={math.hypot(*internals[k]):.3g}" for k in ("s1", "s2"))
        raise SimulationDiverged(
            t,
            f"controller output mu is non-finite (non-finite internals: {bad or 'none'}; {sizes}); "
            f"adaptive estimates overflowed under the '{self.options.integrator}' integrator",
        )
