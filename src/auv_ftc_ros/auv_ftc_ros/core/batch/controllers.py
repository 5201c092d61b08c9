"""The controllers for many runs at once. A law written once against
:class:`auv_ftc_ros.core.ops.Ops` (LOS-PID, open loop, every plug-in) has its batch form from
:mod:`auv_ftc_ros.core.controllers.plugin`; fxtnn (19)-(29) and the baseline are still twins
here, restating their single-run ``compute`` on arrays over the runs (same formulas, same order
of operations; held equal for every option by ``test/test_batch.py``).

``compute`` returns the commands and a mask of the runs whose command is not finite (the single
run raises :class:`auv_msgs_py.errors.SimulationDiverged` there), with the reason per run.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from auv_ftc_ros.core.adaptation import CubicLeakLaw
from auv_ftc_ros.core.batch.reference import BatchRefSample
from auv_ftc_ros.core.controllers.baseline import BaselineController
from auv_ftc_ros.core.controllers.fxtnn import FxtnnController, divergence_message
from auv_ftc_ros.core.ops import ARRAY
from auv_ftc_ros.core.ops import saturate_array as saturate
from auv_ftc_ros.core.yaw_damping import lateral_damping, reference_turn_rate

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Pair = tuple[FloatArray, FloatArray]


class BatchOutput(NamedTuple):
    """Commands and internals of every run, and which runs diverged at this sample."""

    mu: Pair
    internals: dict[str, Pair]
    bad: BoolArray


def run_internals(out: BatchOutput, i: int) -> dict[str, tuple[float, float]]:
    """Run ``i``'s internals as the single-run controller reports them."""
    return {k: (float(a[i]), float(b[i])) for k, (a, b) in out.internals.items()}


def _col(values: Sequence[Any]) -> FloatArray:
    return np.array(values, dtype=float)


def _pairs(objs: Sequence[Any], name: str) -> Pair:
    vals = [np.broadcast_to(np.asarray(getattr(o, name), dtype=float), (2,)) for o in objs]
    arr = np.array(vals)
    return arr[:, 0].copy(), arr[:, 1].copy()


def _same(objs: Sequence[Any], what: str, get: Any) -> Any:
    vals = {get(o) for o in objs}
    if len(vals) != 1:
        raise ValueError(f"the runs of a batch share {what} (it is structural)")
    return vals.pop()


class BatchLaw:
    """:class:`auv_ftc_ros.core.adaptation.CubicLeakLaw` of every run (one law each)."""

    def __init__(self, laws: Sequence[CubicLeakLaw]) -> None:
        self.method = _same(laws, "the adaptation integrator", lambda q: q.method)
        self.g = _col([q._g for q in laws])
        self.gk1, self.gk3 = _col([q._gk1 for q in laws]), _col([q._gk3 for q in laws])
        self.si, self.so = _col([q._scale_in for q in laws]), _col([q._scale_out for q in laws])
        self.linear = np.array([q._linear for q in laws])

    def step(self, theta: FloatArray, drive: FloatArray) -> FloatArray:
        """One period of the scalar laws (``theta``, ``drive``: ``(runs,)``)."""
        if self.method == "euler":
            out: FloatArray = (theta + self.g * drive - self.gk1 * theta
                               - self.gk3 * theta * theta * theta)  # fmt: skip
            return out
        c = theta + self.g * drive
        out = np.where(self.linear, c * self.so, self.so * np.sinh(np.arcsinh(c * self.si) / 3.0))
        return out

    def step_outer(self, theta: FloatArray, left: FloatArray, right: FloatArray) -> FloatArray:
        """One period of the matrix law (27): ``theta`` ``(runs, 2, nodes)``, ``drive`` the outer
        product of ``left`` ``(runs, 2)`` and ``right`` ``(runs, nodes)``; returns the new one.
        """
        scratch = (self.g[:, None] * left)[:, :, None] * right[:, None, :]
        if self.method == "euler":
            gk1, gk3 = self.gk1[:, None, None], self.gk3[:, None, None]
            out: FloatArray = theta + (scratch - gk1 * theta - gk3 * theta * theta * theta)
            return out
        scratch = scratch + theta
        so = self.so[:, None, None]
        if self.linear.all():
            out = scratch * so
            return out
        core = so * np.sinh(np.arcsinh(scratch * self.si[:, None, None]) * (1.0 / 3.0))
        out = (
            np.where(self.linear[:, None, None], scratch * so, core) if self.linear.any() else core
        )
        return out


class BatchBasis:
    """:class:`auv_ftc_ros.core.rbf.RBFBasis` of every run (their widths may differ)."""

    def __init__(self, bases: Sequence[Any]) -> None:
        self.nodes = _same(bases, "the number of RBF nodes", lambda b: b.nodes)
        self.expand = np.array([b._expand for b in bases])  # (runs, nodes, 4)

    def __call__(self, z0: FloatArray, z1: FloatArray) -> FloatArray:
        """``phi`` of every run, ``(runs, nodes)``."""
        zn = np.hypot(z0, z1)
        zvec = np.stack([z0, z1, np.ones_like(z0), zn * zn], axis=1)  # (runs, 4)
        arg = np.einsum("njk,nk->nj", self.expand, zvec)
        np.minimum(arg, 0.0, out=arg)
        out: FloatArray = np.exp(arg)
        return out


def _rotated(c: FloatArray, s: FloatArray, x: FloatArray, y: FloatArray) -> Pair:
    """``R(psi)^T [x, y]``: a world vector in the body frame."""
    return c * x + s * y, -s * x + c * y


class BatchFxtnn:
    """:class:`auv_ftc_ros.core.controllers.fxtnn.FxtnnController` of every run."""

    def __init__(self, ctls: Sequence[FxtnnController]) -> None:
        self.n = len(ctls)
        self.ts = _same(ctls, "the control period", lambda c: c.control_period)
        for name in ("gain_scaling", "integrator", "nn_input"):
            _same(ctls, f"options.{name}", lambda c, k=name: getattr(c.options, k))
        self.gain_scaling = ctls[0].options.gain_scaling
        self.integrator = ctls[0].options.integrator
        self.nn_input = ctls[0].options.nn_input
        g = [c.gains for c in ctls]
        o = [c.options for c in ctls]
        self.l = _col([x.l for x in g])
        self.iota = _col([x.iota for x in g])
        self.iota2 = self.iota * self.iota
        self.inv_aleph = 1.0 / _col([x.aleph for x in g])
        self.k11, self.k12 = _pairs(g, "k11"), _pairs(g, "k12")
        self.k21, self.k22 = _pairs(g, "k21"), _pairs(g, "k22")
        bound = _col([x.alpha_bound for x in o])
        self.inv_bound2 = np.where(bound > 0.0, 1.0 / np.where(bound > 0.0, bound, 1.0) ** 2, 0.0)
        xi0 = (_col([x.m11_nominal for x in o]), _col([x.m33_nominal for x in o]) / self.l)
        one = np.ones(self.n)
        scaled = self.gain_scaling != "none"
        xi0 = xi0 if scaled else (one, one)
        self.mult = xi0 if self.gain_scaling == "estimate" else (one, one)
        self.scale = (one, one) if self.gain_scaling == "estimate" else xi0
        mu_max = np.array([x.mu_max for x in o], dtype=float)
        self.mu_max = (np.where(mu_max[:, 0] > 0, mu_max[:, 0], np.inf),
                       np.where(mu_max[:, 1] > 0, mu_max[:, 1], np.inf))  # fmt: skip
        self.damp = _col([x.yaw_damping for x in o])
        self.band = _col([x.yaw_damping_deadband for x in o])
        self.ref_speed = _col([c.ref_speed for c in ctls])
        self.basis = BatchBasis([c.basis for c in ctls])
        self.w_law = BatchLaw([c._w_law for c in ctls])
        self.xi_laws = [BatchLaw([c._xi_laws[i] for c in ctls]) for i in range(2)]
        self.h_laws = [BatchLaw([c._h_laws[i] for c in ctls]) for i in range(2)]
        self.xi_init = _col([x.xi_init for x in o])
        self.reset()

    def reset(self) -> None:
        """Initial estimates of every run."""
        self.w = np.zeros((self.n, 2, self.basis.nodes))
        self.h = [np.zeros(self.n), np.zeros(self.n)]
        self.xi = [self.xi_init.copy(), self.xi_init.copy()]

    def compute(self, t: float, state: Sequence[FloatArray], ref: BatchRefSample,
                active: BoolArray) -> BatchOutput:  # fmt: skip
        """(19)-(26) for every run, then one step of (27)-(29) for the ``active`` ones."""
        x, y, psi, u, v, r = state
        l, iota, iota2 = self.l, self.iota, self.iota2
        c, s = np.cos(psi), np.sin(psi)
        vl = v + l * r
        vl = vl + lateral_damping(u, r, reference_turn_rate(ref.vel, ref.acc, ARRAY), self.damp,
                                  self.band, ARRAY)  # fmt: skip
        eta2 = (u * c - vl * s, u * s + vl * c)
        (px, py), (vx, vy) = ref.pos, ref.vel
        s1x, s1y = x + l * c - px, y + l * s - py  # (19), (8)
        n1 = np.sqrt(s1x * s1x + s1y * s1y + iota2)
        fbx = -self.k11[0] * s1x / n1 - self.k12[0] * s1x * s1x * s1x  # (22)
        fby = -self.k11[1] * s1y / n1 - self.k12[1] * s1y * s1y * s1y
        shrink = np.sqrt(1.0 + (fbx * fbx + fby * fby) * self.inv_bound2)
        fbx, fby = fbx / shrink, fby / shrink
        ax, ay = fbx + vx, fby + vy
        s2x, s2y = eta2[0] - ax, eta2[1] - ay  # (20)
        if self.nn_input == "ref_velocity":
            z = (vx / self.ref_speed, vy / self.ref_speed)
        elif self.nn_input == "velocity":
            z = (eta2[0] / self.ref_speed, eta2[1] / self.ref_speed)
        else:
            z = eta2
        phi = self.basis(*z)  # (7b)
        nn = np.einsum("nij,nj->ni", self.w, phi)
        hx, hy = self.h
        thx, thy = np.tanh(s2x * self.inv_aleph), np.tanh(s2y * self.inv_aleph)
        n2 = np.sqrt(s2x * s2x + s2y * s2y + iota2)
        betax = self.k21[0] * s2x / n2 + self.k22[0] * s2x * s2x * s2x + nn[:, 0] + hx * thx
        betay = self.k21[1] * s2y / n2 + self.k22[1] * s2y * s2y * s2y + nn[:, 1] + hy * thy
        eu, er = _rotated(c, s, s2x, s2y)  # (25) per channel in the body frame
        bu, br = _rotated(c, s, betax, betay)
        xi_u, xi_r = self.xi
        xh_u, xh_r = self.mult[0] * xi_u, self.mult[1] * xi_r
        zu = xh_u * eu * bu
        mu_u = -self.scale[0] * eu * xh_u * xh_u * bu * bu / np.sqrt(zu * zu + iota)
        zr = xh_r * er * br
        mu_r = -self.scale[1] * er * xh_r * xh_r * br * br / np.sqrt(zr * zr + iota)
        mu_u, mu_r = saturate(mu_u, self.mu_max[0]), saturate(mu_r, self.mu_max[1])
        bad = ~(np.isfinite(mu_u) & np.isfinite(mu_r))
        w_norm = np.sqrt(np.sum(self.w * self.w, axis=2))
        internals = {"s1": (s1x, s1y), "s2": (s2x, s2y), "alpha": (ax, ay),
                     "beta": (betax, betay), "xi_hat": (xh_u, xh_r), "h_hat": (hx, hy),
                     "w_norm": (w_norm[:, 0], w_norm[:, 1])}  # fmt: skip
        step = active & ~bad
        new_w = self.w_law.step_outer(self.w, np.stack([s2x, s2y], axis=1), phi)  # (27)
        self.w = np.where(step[:, None, None], new_w, self.w)
        new_xi = [self.xi_laws[0].step(xi_u, bu * eu), self.xi_laws[1].step(xi_r, br * er)]
        new_h = [self.h_laws[0].step(hx, thx * s2x), self.h_laws[1].step(hy, thy * s2y)]
        self.xi = [np.where(step, a, b) for a, b in zip(new_xi, self.xi, strict=True)]  # (28)
        self.h = [np.where(step, a, b) for a, b in zip(new_h, self.h, strict=True)]  # (29)
        return BatchOutput((mu_u, mu_r), internals, bad)

    def reason(self, i: int, out: BatchOutput) -> str:
        """The single-run controller's words for run ``i``'s divergence."""
        return divergence_message(run_internals(out, i), self.integrator)


class BatchBaseline:
    """:class:`auv_ftc_ros.core.controllers.baseline.BaselineController` of every run."""

    def __init__(self, ctls: Sequence[BaselineController]) -> None:
        self.n = len(ctls)
        g = [c.gains for c in ctls]
        self.l = _col([x.l for x in g])
        self.k1, self.k2 = _pairs(g, "k1"), _pairs(g, "k2")
        self.xi0 = (_col([x.m11_nominal for x in g]), _col([x.m33_nominal for x in g]) / self.l)
        self.mu_max = _pairs(g, "mu_max")
        self.alpha_bound2 = _col([x.alpha_bound for x in g]) ** 2
        self.damp = _col([x.yaw_damping for x in g])
        self.band = _col([x.yaw_damping_deadband for x in g])
        self.ref_speed = _col([c.ref_speed for c in ctls])
        self.basis = BatchBasis([c.basis for c in ctls])
        self.w_law = BatchLaw([c._w_law for c in ctls])
        self.reset()

    def reset(self) -> None:
        """Zero NN weights."""
        self.w = np.zeros((self.n, 2, self.basis.nodes))

    def compute(self, t: float, state: Sequence[FloatArray], ref: BatchRefSample,
                active: BoolArray) -> BatchOutput:  # fmt: skip
        """The backstepping command, then one NN step for the ``active`` runs."""
        x, y, psi, u, v, r = state
        c, s = np.cos(psi), np.sin(psi)
        vl = v + self.l * r
        vl = vl + lateral_damping(u, r, reference_turn_rate(ref.vel, ref.acc, ARRAY), self.damp,
                                  self.band, ARRAY)  # fmt: skip
        eta2 = (u * c - vl * s, u * s + vl * c)
        s1 = (x + self.l * c - ref.pos[0], y + self.l * s - ref.pos[1])
        fb = (-self.k1[0] * s1[0], -self.k1[1] * s1[1])
        shrink = np.sqrt(1.0 + (fb[0] * fb[0] + fb[1] * fb[1]) / self.alpha_bound2)
        alpha = (fb[0] / shrink + ref.vel[0], fb[1] / shrink + ref.vel[1])
        s2 = (eta2[0] - alpha[0], eta2[1] - alpha[1])
        phi = self.basis(ref.vel[0] / self.ref_speed, ref.vel[1] / self.ref_speed)
        nn = np.einsum("nij,nj->ni", self.w, phi)
        beta = (self.k2[0] * s2[0] + nn[:, 0], self.k2[1] * s2[1] + nn[:, 1])
        b = _rotated(c, s, beta[0], beta[1])
        mu_u = saturate(-self.xi0[0] * b[0], self.mu_max[0])
        mu_r = saturate(-self.xi0[1] * b[1], self.mu_max[1])
        bad = ~(np.isfinite(mu_u) & np.isfinite(mu_r))
        internals = {"s1": s1, "s2": s2, "alpha": alpha, "beta": beta}
        step = active & ~bad
        new_w = self.w_law.step_outer(self.w, np.stack(s2, axis=1), phi)
        self.w = np.where(step[:, None, None], new_w, self.w)
        return BatchOutput((mu_u, mu_r), internals, bad)

    def reason(self, i: int, out: BatchOutput) -> str:
        """The single-run controller's words."""
        return "baseline controller output mu is non-finite"


class BatchController(Protocol):
    """What the batch loop asks of the runs' controllers."""

    def reset(self) -> None:
        """Every run's initial state."""

    def compute(
        self, t: float, state: Sequence[FloatArray], ref: BatchRefSample, active: BoolArray
    ) -> BatchOutput:
        """Commands of every run; states of the ``active`` ones advanced."""

    def reason(self, i: int, out: BatchOutput) -> str:
        """Why run ``i``'s command is not finite."""


def batch_controller(ctls: Sequence[Any]) -> BatchController:
    """The batch form of the runs' controllers (all of one type).

    Raises:
        ValueError: controllers of different types, or one without a batch form.

    """
    kinds = {type(c) for c in ctls}
    if len(kinds) != 1:
        raise ValueError("the runs of a batch share the controller type")
    kind = kinds.pop()
    batch_form = getattr(kind, "batch_form", None)  # a law written once (core/controllers/plugin)
    if batch_form is not None:
        form: BatchController = batch_form(ctls)
        return form
    table: dict[type, Any] = {
        FxtnnController: BatchFxtnn,
        BaselineController: BatchBaseline,
    }
    if kind not in table:
        raise ValueError(f"no batch form of {kind.__name__}")
    out: BatchController = table[kind](ctls)
    return out
