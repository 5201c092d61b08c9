"""Many plants at once: eqs. (1)-(3) with RK4 and zero-order hold for ``n`` runs, numpy arrays over
the run axis (the batch simulator of campaigns).

The integrator, :func:`rk4_period_stacked`, is the single-run plant's
:func:`auv_plant_sim.simulator.rk4_period` with the three velocities held as one ``(3, n)``
array: each stage's eqs. (2)-(3) are seven array operations for the three together instead of
fifteen, and the constants are 0-d arrays (numpy converts a Python float at every call). It is
a twin kept for speed: numpy's cost per call, not its arithmetic, bounds a batch of a few hundred
runs, and the plant was the largest part of a campaign's time (about 1.1 of 2.7 ms per control
period for 128 runs). A/B on 2026-12-17, both versions in one process, alternated, 15 x 100
periods of 128 paper plants, three times: median 1.01-1.03 ms a period with ``rk4_period``,
0.73-0.74 ms stacked (docs/performance.md). The
same operations in the same order per element, and numpy's ``cos``/``sin`` return ``math``'s
bits here, so a run of the batch follows the single-run plant to the bit
(``test/test_batch.py::test_batch_plant_is_the_single_run_plant`` holds them equal, with a
current, per-run masses and divergent inputs). What is batch-only besides: the stacking of the
plants' parameters, the disturbances sampled per run (the same objects as the single-run
plants'), the limits checked per run.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from auv_msgs_py.state import STATE_NAMES
from auv_msgs_py.timebase import seconds
from auv_plant_sim.disturbances import NoDisturbance, PaperSinusoids
from auv_plant_sim.simulator import (
    PlantSimulator,
    current_damping,
    limit_violation,
    period_detail,
)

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
        if (
            any((p.dt_ns, p.t0_ns) != (self.dt_ns, plants[0].t0_ns) for p in plants)
            or len(kinds) != 1
        ):
            raise ValueError("the plants of a batch share dt, t0 and the kind of disturbance")
        self.t0_ns = plants[0].t0_ns
        self.plants = list(plants)
        self.kind = kinds.pop()
        params = [p.params for p in plants]
        limits = [p.limits for p in plants]
        self.m11, self.m22, self.m33 = (_col(params, k) for k in ("m11", "m22", "m33"))
        self.d11, self.d22, self.d33 = (_col(params, k) for k in ("d11", "d22", "d33"))
        self.max_speed = _col(limits, "max_speed")
        self.max_yaw_rate = _col(limits, "max_yaw_rate")
        self.max_position = _col(limits, "max_position")
        # the same masses for every run: a disturbance without a per-run part is one column
        self._shared_forcing = all(bool((m == m[0]).all()) for m in (self.m11, self.m22, self.m33))
        self.reset()

    def reset(self) -> None:
        """Back to the initial states, time and disturbance states."""
        x0 = np.array([p.initial_state for p in self.plants], dtype=float).T  # (6, n)
        self.state = [x0[i].copy() for i in range(6)]
        self.steps = 0
        self.t_ns = self.t0_ns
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
        times = seconds(self.t0_ns) + half * half_steps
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
        forcing = self._forces[2 * k : 2 * (k + n_sub) + 1]
        current = None if self._current is None else self._current[2 * k : 2 * (k + n_sub) + 1]
        self.state = rk4_period_stacked(self.state, tau_u, tau_r, forcing, current, self.dt, self)
        self.steps += n_sub
        self.t_ns = self.t0_ns + self.steps * self.dt_ns
        self.t = seconds(self.t_ns)

    def _body_disturbance(self, k: int) -> None:
        fu, fv, fr = self._body_forces[k]
        if self._body_current is None:
            self.last_disturbance = (fu, fv, fr)
            return
        cx, cy = self._body_current[k]
        self.last_disturbance = current_damping(
            fu, fv, fr, cx, cy, self.state[2], self, np.cos, np.sin
        )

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


def rk4_period_stacked(
    state: Sequence[FloatArray],
    tau_u: FloatArray,
    tau_r: FloatArray,
    forcing: FloatArray,
    current: FloatArray | None,
    dt: float,
    p: BatchPlant,
) -> list[FloatArray]:
    """:func:`auv_plant_sim.simulator.rk4_period` for a batch, the velocities stacked (see the
    module docstring): the same stage arithmetic, element for element.

    Args:
        state: ``[x, y, psi, u, v, r]``, ``(n,)`` arrays (not changed: new arrays are returned).
        tau_u: surge force per run, held over the period.
        tau_r: yaw moment per run.
        forcing: ``(2 m + 1, 3, n or 1)``, the disturbance forces divided by the inertia and
            multiplied by ``dt/2`` at the half steps of the period's ``m`` RK4 steps.
        current: ``(2 m + 1, 2, n)``, the current ``c_x, c_y`` at the same times, or ``None``.
        dt: the RK4 step (s).
        p: the plants' stacked coefficients.

    Returns:
        The state at the end of the period, ``[x, y, psi, u, v, r]`` (``u, v, r`` are rows of
        one ``(3, n)`` array).

    """
    x, y, psi = state[0], state[1], state[2]
    vel = np.stack(state[3:])  # u, v, r
    h = 0.5 * dt
    im11, im22, im33 = h / p.m11, h / p.m22, h / p.m33
    # eqs. (2)-(3) divided through by the inertia, times dt/2, as rk4_period's a_uvr ... a_rr:
    # row i of the velocity derivative is prod[i] * vel[first[i]] * vel[second[i]]
    # - damp[i] * vel[i] + g[i]: u' = a_uvr v r - a_uu u + ..., v' = a_vur u r ..., r' = a_ruv u v
    prod = np.stack([p.m22 * im11, -p.m11 * im22, (p.m11 - p.m22) * im33])
    damp = np.stack([p.d11 * im11, p.d22 * im22, p.d33 * im33])
    first, second = np.array([1, 0, 0]), np.array([2, 2, 1])  # take(): a list index is 6x slower
    # tau is held over the period: g = forcing + tau for every half step at once (g_v = f_v, no
    # term added, exactly as rk4_period)
    g_all = forcing.copy() if forcing.shape[2] == p.n else np.repeat(forcing, p.n, axis=2)
    g_all[:, 0] += tau_u * im11
    g_all[:, 2] += tau_r * im33
    d11, d22 = p.d11 * im11, p.d22 * im22  # damping of the current (relative velocity)
    # the constants as 0-d arrays: numpy converts a Python float at every call (1.37 against
    # 1.02 us a product of 128 runs); the same float64 products
    h_, dt_, h6, third, two = (np.array(c) for c in (h, dt, dt / 6.0, 1.0 / 3.0, 2.0))

    def rates(ps: FloatArray, v: FloatArray, j: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """dx, dy and the velocities' derivative times dt/2 at heading ``ps``, velocities ``v``
        and half step ``j``.
        """
        c, s = np.cos(ps), np.sin(ps)
        g = g_all[j]
        if current is not None:
            cx, cy = current[j]
            g = g.copy()
            g[0] = g[0] + d11 * (c * cx + s * cy)
            g[1] = g[1] + d22 * (c * cy - s * cx)
        us, vs = v[0], v[1]
        dv = prod * v.take(first, 0) * v.take(second, 0) - damp * v + g
        return us * c - vs * s, us * s + vs * c, dv

    for j in range(0, len(forcing) - 1, 2):
        dx1, dy1, dv1 = rates(psi, vel, j)  # stage 1, at t
        v2 = vel + dv1
        dx2, dy2, dv2 = rates(psi + h_ * vel[2], v2, j + 1)  # stage 2, at t + dt/2
        v3 = vel + dv2
        dx3, dy3, dv3 = rates(psi + h_ * v2[2], v3, j + 1)  # stage 3, at t + dt/2
        v4 = vel + two * dv3
        dx4, dy4, dv4 = rates(psi + dt_ * v3[2], v4, j + 2)  # stage 4, at t + dt
        x = x + h6 * (dx1 + two * (dx2 + dx3) + dx4)
        y = y + h6 * (dy1 + two * (dy2 + dy3) + dy4)
        psi = psi + h6 * (vel[2] + two * (v2[2] + v3[2]) + v4[2])
        vel = vel + third * (dv1 + two * (dv2 + dv3) + dv4)
    return [x, y, psi, vel[0], vel[1], vel[2]]
