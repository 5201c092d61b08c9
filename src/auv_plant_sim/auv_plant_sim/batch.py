"""Many plants at once: eqs. (1)-(3) with RK4 and zero-order hold for ``n`` runs, numpy arrays over
the run axis (the batch simulator of campaigns).

The arithmetic is :func:`auv_plant_sim.simulator._rk4_period`'s, operation for operation, on arrays
instead of floats: the same products in the same order, and numpy's ``cos``/``sin`` return the
same bits as ``math``'s here, so a run of the batch follows the single-run plant exactly
(``test/test_batch.py`` holds them equal). It is the second statement of the integrator, kept
because one statement for floats and arrays would cost the single-run loop its speed; the
disturbances are the same objects as the single-run plant's, sampled per run.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from auv_msgs_py.state import STATE_NAMES
from auv_msgs_py.timebase import seconds
from auv_plant_sim.disturbances import NoDisturbance, PaperSinusoids
from auv_plant_sim.simulator import PlantSimulator, limit_violation, period_detail

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def _col(objs: Sequence[object], name: str) -> FloatArray:
    return np.array([getattr(o, name) for o in objs], dtype=float)


class BatchPlant:
    """``n`` plants sharing ``dt`` and the kind of disturbance, each with its own parameters,
    initial state, disturbance parameters and divergence limits.

    Args:
        plants: one configured single-run plant per run (the builders' output); their parameters
            are stacked, their disturbance objects sampled per run.

    Raises:
        ValueError: plants that differ in ``dt`` or in the kind of disturbance.

    """

    CHUNK_STEPS = PlantSimulator.CHUNK_STEPS

    def __init__(self, plants: Sequence[PlantSimulator]) -> None:
        if not plants:
            raise ValueError("a batch needs at least one plant")
        self.n = len(plants)
        self.dt = plants[0].dt
        self.dt_ns = plants[0].dt_ns
        kinds = {type(p.disturbance) for p in plants}
        if any(p.dt_ns != self.dt_ns for p in plants) or len(kinds) != 1:
            raise ValueError("the plants of a batch share dt and the kind of disturbance")
        self.plants = list(plants)
        self.kind = kinds.pop()
        params = [p.params for p in plants]
        limits = [p.limits for p in plants]
        self.m11, self.m22, self.m33 = (_col(params, k) for k in ("m11", "m22", "m33"))
        self.d11, self.d22, self.d33 = (_col(params, k) for k in ("d11", "d22", "d33"))
        self.max_speed = _col(limits, "max_speed")
        self.max_yaw_rate = _col(limits, "max_yaw_rate")
        self.max_position = _col(limits, "max_position")
        h = 0.5 * self.dt
        im11, im22, im33 = h / self.m11, h / self.m22, h / self.m33
        self._im = (im11, im22, im33)
        # eqs. (2)-(3) divided through by the inertia, times dt/2 (as the single-run plant)
        self._a = (self.m22 * im11, self.d11 * im11, -self.m11 * im22, self.d22 * im22,
                   (self.m11 - self.m22) * im33, self.d33 * im33)  # fmt: skip
        self._dcur = (self.d11 * im11, self.d22 * im22)
        # the same masses for every run: a disturbance without a per-run part is one column
        self._shared_forcing = all(bool((m == m[0]).all()) for m in (self.m11, self.m22, self.m33))
        self.reset()

    def reset(self) -> None:
        """Back to the initial states, time and disturbance states."""
        x0 = np.array([p.initial_state for p in self.plants], dtype=float).T  # (6, n)
        self.state = [x0[i].copy() for i in range(6)]
        self.steps = 0
        self.t_ns = self.plants[0]._t0_ns
        self.t = seconds(self.t_ns)
        for p in self.plants:
            p.disturbance.reset()
        self._chunk_start, self._chunk_steps = 0, 0
        self._forces: FloatArray = np.zeros((0, 3, self.n))
        self._current: FloatArray | None = None
        self.last_disturbance = (np.zeros(self.n), np.zeros(self.n), np.zeros(self.n))

    def substeps(self, period: float) -> int:
        """RK4 steps per control period (checked as the single-run plant checks it)."""
        return self.plants[0].substeps(period)

    def _sample(self, first: int, steps: int) -> None:
        """Disturbances of the RK4 steps ``first ...`` at their half steps, per run: the same
        sample times, the same objects and the same arithmetic as the single-run plant.
        """
        half = 0.5 * self.dt
        half_steps = np.arange(2 * first, 2 * (first + steps) + 1, dtype=np.float64)
        times = seconds(self.plants[0]._t0_ns) + half * half_steps
        n_half = len(times)
        if self.kind is NoDisturbance:
            forces = np.zeros((n_half, 3, 1 if self._shared_forcing else self.n))
            current = None
        elif self.kind is PaperSinusoids:
            base = PaperSinusoids(1.0).sample(times)[0]
            scale = np.array([d.scale for d in self._disturbances(PaperSinusoids)])
            if self._shared_forcing and (scale == scale[0]).all():  # one column for every run
                forces = scale[0] * base[:, :, None]
            else:
                forces = scale[None, None, :] * base[:, :, None]
            current = None
        else:  # the current: one seeded process per run
            forces = np.zeros((n_half, 3, self.n))
            samples = [p.disturbance.sample(times)[1] for p in self.plants]
            current = np.stack([c for c in samples if c is not None], axis=2)
        self._body_forces = forces[::2].copy()
        self._body_current = None if current is None else current[::2].copy()
        im = np.array([half / self.m11, half / self.m22, half / self.m33])  # (3, n)
        if forces.shape[2] == 1:
            im = im[:, :1]
        self._forces = forces * im[None, :, :]
        self._current = current
        self._chunk_start, self._chunk_steps = first, steps

    def step(self, tau_u: FloatArray, tau_r: FloatArray, period: float) -> None:
        """Hold ``tau`` over one period for every run and integrate (results in ``state``)."""
        n_sub = self.substeps(period)
        k = self.steps - self._chunk_start
        if k < 0 or k + n_sub > self._chunk_steps:
            self._sample(self.steps, max(n_sub, self.CHUNK_STEPS))
            k = 0
        self._body_disturbance(k)
        f = self._forces[2 * k : 2 * (k + n_sub) + 1]
        cur = None if self._current is None else self._current[2 * k : 2 * (k + n_sub) + 1]
        self.state = _rk4_period_batch(self.state, tau_u, tau_r, f, cur, self.dt, self)
        self.steps += n_sub
        self.t_ns = self.plants[0]._t0_ns + self.steps * self.dt_ns
        self.t = seconds(self.t_ns)

    def _body_disturbance(self, k: int) -> None:
        fu, fv, fr = self._body_forces[k]
        if self._body_current is None:
            self.last_disturbance = (fu, fv, fr)
            return
        cx, cy = self._body_current[k]
        psi = self.state[2]
        c, s = np.cos(psi), np.sin(psi)
        self.last_disturbance = (fu + self.d11 * (c * cx + s * cy),
                                 fv + self.d22 * (c * cy - s * cx), fr)  # fmt: skip

    def _disturbances(self, kind: type[PaperSinusoids]) -> list[PaperSinusoids]:
        return [p.disturbance for p in self.plants if isinstance(p.disturbance, kind)]

    def within_limits(self) -> BoolArray:
        """Runs whose state is finite and inside their divergence limits."""
        x, y, psi, u, v, r = self.state
        ok: BoolArray = (np.abs(u) <= self.max_speed) & (np.abs(v) <= self.max_speed)
        ok &= np.abs(r) <= self.max_yaw_rate
        ok &= (np.abs(x) <= self.max_position) & (np.abs(y) <= self.max_position)
        ok &= np.abs(psi) < np.inf
        return ok

    def run_state(self, i: int) -> list[float]:
        """Run ``i``'s state ``[x, y, psi, u, v, r]``."""
        return [float(a[i]) for a in self.state]

    def divergence_detail(self, i: int, t0: float, tau_u: float, tau_r: float) -> str:
        """Why run ``i`` left its limits in the period from ``t0`` under ``tau``, with its state
        (the single-run plant's words).
        """
        state = self.run_state(i)
        reason = limit_violation(state, self.plants[i].limits) or "no limit broken"
        values = ", ".join(f"{n}={q:.6g}" for n, q in zip(STATE_NAMES, state, strict=True))
        return f"{period_detail(reason, tau_u, tau_r, t0)}; state {values}"


def _rk4_period_batch(
    state: list[FloatArray],
    tau_u: FloatArray,
    tau_r: FloatArray,
    forcing: FloatArray,
    current: FloatArray | None,
    dt: float,
    p: BatchPlant,
) -> list[FloatArray]:
    """:func:`auv_plant_sim.simulator._rk4_period` on arrays (``forcing`` ``(2n+1, 3, runs)``,
    ``current`` ``(2n+1, 2, runs)``), stage for stage (see the module docstring; stacking
    ``u, v, r`` into one array was measured no faster).
    """
    x, y, psi, u, v, r = state
    h = 0.5 * dt
    im11, _, im33 = p._im
    a_uvr, a_uu, a_vur, a_vv, a_ruv, a_rr = p._a
    tu, tr = tau_u * im11, tau_r * im33
    d11, d22 = p._dcur
    cos, sin = np.cos, np.sin
    h6, third = dt / 6.0, 1.0 / 3.0
    n = (len(forcing) - 1) // 2
    fu0, fv0, fr0 = forcing[0]
    cur = current is not None
    if current is not None:
        cx0, cy0 = current[0]
    for j in range(n):
        fum, fvm, frm = forcing[2 * j + 1]
        fu1, fv1, fr1 = forcing[2 * j + 2]
        if current is not None:
            cxm, cym = current[2 * j + 1]
            cx1, cy1 = current[2 * j + 2]
        # stage 1, at t
        c, s = cos(psi), sin(psi)
        g1, g2, g3 = fu0 + tu, fv0, fr0 + tr
        if cur:
            g1 = g1 + d11 * (c * cx0 + s * cy0)
            g2 = g2 + d22 * (c * cy0 - s * cx0)
        dx1, dy1 = u * c - v * s, u * s + v * c  # (1a), (1b)
        du1 = a_uvr * v * r - a_uu * u + g1  # (2a), (3a)
        dv1 = a_vur * u * r - a_vv * v + g2  # (2b), (3b)
        dr1 = a_ruv * u * v - a_rr * r + g3  # (2c), (3c)
        # stage 2, at t + dt/2
        ps, us, vs, rs2 = psi + h * r, u + du1, v + dv1, r + dr1
        c, s = cos(ps), sin(ps)
        g1, g2, g3 = fum + tu, fvm, frm + tr
        if cur:
            g1m, g2m = g1, g2
            g1 = g1 + d11 * (c * cxm + s * cym)
            g2 = g2 + d22 * (c * cym - s * cxm)
        dx2, dy2 = us * c - vs * s, us * s + vs * c
        du2 = a_uvr * vs * rs2 - a_uu * us + g1
        dv2 = a_vur * us * rs2 - a_vv * vs + g2
        dr2 = a_ruv * us * vs - a_rr * rs2 + g3
        # stage 3, at t + dt/2
        ps, us, vs, rs3 = psi + h * rs2, u + du2, v + dv2, r + dr2
        c, s = cos(ps), sin(ps)
        if cur:
            g1 = g1m + d11 * (c * cxm + s * cym)
            g2 = g2m + d22 * (c * cym - s * cxm)
        dx3, dy3 = us * c - vs * s, us * s + vs * c
        du3 = a_uvr * vs * rs3 - a_uu * us + g1
        dv3 = a_vur * us * rs3 - a_vv * vs + g2
        dr3 = a_ruv * us * vs - a_rr * rs3 + g3
        # stage 4, at t + dt
        ps, us, vs, rs4 = psi + dt * rs3, u + 2.0 * du3, v + 2.0 * dv3, r + 2.0 * dr3
        c, s = cos(ps), sin(ps)
        g1, g2, g3 = fu1 + tu, fv1, fr1 + tr
        if cur:
            g1 = g1 + d11 * (c * cx1 + s * cy1)
            g2 = g2 + d22 * (c * cy1 - s * cx1)
        dx4, dy4 = us * c - vs * s, us * s + vs * c
        du4 = a_uvr * vs * rs4 - a_uu * us + g1
        dv4 = a_vur * us * rs4 - a_vv * vs + g2
        dr4 = a_ruv * us * vs - a_rr * rs4 + g3
        x = x + h6 * (dx1 + 2.0 * (dx2 + dx3) + dx4)
        y = y + h6 * (dy1 + 2.0 * (dy2 + dy3) + dy4)
        psi = psi + h6 * (r + 2.0 * (rs2 + rs3) + rs4)
        u = u + third * (du1 + 2.0 * (du2 + du3) + du4)
        v = v + third * (dv1 + 2.0 * (dv2 + dv3) + dv4)
        r = r + third * (dr1 + 2.0 * (dr2 + dr3) + dr4)
        fu0, fv0, fr0 = fu1, fv1, fr1
        if cur:
            cx0, cy0 = cx1, cy1
    return [x, y, psi, u, v, r]
