"""Fixed-step RK4 plant simulator with zero-order-hold input and divergence detection.

The inner loop is written on Python floats on purpose: for a 6-state model, numpy's per-call
overhead is larger than the arithmetic, and this loop dominates the run time (benchmarked by
``auv-ftc bench sim``). :func:`auv_plant_sim.model.state_derivative` is the readable reference it
is tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auv_msgs_py.timebase import period_ns, seconds, to_ns
from auv_plant_sim.disturbances import Disturbance, NoDisturbance
from auv_plant_sim.model import STATE_NAMES, PlantParams

FloatArray = NDArray[np.float64]


class SimulationDiverged(RuntimeError):
    """The state left the finite / plausible region; carries where and why."""

    def __init__(self, t: float, reason: str, state: FloatArray | None = None) -> None:
        self.t = float(t)
        self.reason = reason
        self.state = None if state is None else np.array(state, dtype=float)
        self.detail = reason
        if self.state is not None:
            self.detail += "; state " + ", ".join(
                f"{n}={v:.6g}" for n, v in zip(STATE_NAMES, self.state, strict=True)
            )
        super().__init__(f"diverged at t={self.t:.4f} s: {self.detail}")


@dataclass(frozen=True)
class DivergenceLimits:
    """Bounds past which the plant state is treated as diverged (not physically meaningful)."""

    max_speed: float = 100.0  # m/s, on |u| and |v|
    max_yaw_rate: float = 20.0  # rad/s
    max_position: float = 1.0e6  # m, on |x| and |y|


def _rk4_period(
    state: list[float],
    tau_u: float,
    tau_r: float,
    forces: list[list[float]],
    current: list[list[float]] | None,
    dt: float,
    n_sub: int,
    p: PlantParams,
) -> list[float]:
    """Integrate ``n_sub`` RK4 steps of eqs. (1)-(3) with ``tau`` held (zero-order hold).

    ``forces[j]`` (and ``current[j]``, ``None`` for still water) are sampled at
    ``t0 + j dt / 2``, j = 0..2 n_sub (the stage times). The four stages are written out
    by hand: a helper call per stage costs more than the arithmetic.
    """
    x, y, psi, u, v, r = state
    im11, im22, im33 = 1.0 / p.m11, 1.0 / p.m22, 1.0 / p.m33
    # eqs. (2)-(3) divided through by the inertia: u' = A_uvr v r - A_uu u + (tau_u + d_eu)/m11 ...
    a_uvr, a_uu = p.m22 * im11, p.d11 * im11
    a_vur, a_vv = -p.m11 * im22, p.d22 * im22
    a_ruv, a_rr = (p.m11 - p.m22) * im33, p.d33 * im33
    # forcing per stage, tau included (tau is held over the period)
    fu = [(tau_u + f[0]) * im11 for f in forces]
    fv = [f[1] * im22 for f in forces]
    fr = [(tau_r + f[2]) * im33 for f in forces]
    if current is not None:  # still water skips the current's damping force entirely
        d11, d22 = p.d11 * im11, p.d22 * im22
    cos, sin = math.cos, math.sin
    h2 = 0.5 * dt
    h6 = dt / 6.0
    for k in range(n_sub):
        j = 2 * k
        # stage 1
        c, s = cos(psi), sin(psi)
        f1, f2, f3 = fu[j], fv[j], fr[j]
        if current is not None:
            cx, cy = current[j]
            f1 += d11 * (c * cx + s * cy)
            f2 += d22 * (c * cy - s * cx)
        a1, a2, a3 = u * c - v * s, u * s + v * c, r  # (1a)-(1c)
        a4 = a_uvr * v * r - a_uu * u + f1  # (2a), (3a)
        a5 = a_vur * u * r - a_vv * v + f2  # (2b), (3b)
        a6 = a_ruv * u * v - a_rr * r + f3  # (2c), (3c)
        # stage 2
        ps, us, vs, rs = psi + h2 * a3, u + h2 * a4, v + h2 * a5, r + h2 * a6
        c, s = cos(ps), sin(ps)
        f1, f2, f3 = fu[j + 1], fv[j + 1], fr[j + 1]
        if current is not None:
            cx, cy = current[j + 1]
            g1, g2 = d11 * (c * cx + s * cy), d22 * (c * cy - s * cx)
            f1m, f2m = f1, f2  # stage 3 shares the stage time, not the heading
            f1 += g1
            f2 += g2
        b1, b2, b3 = us * c - vs * s, us * s + vs * c, rs
        b4 = a_uvr * vs * rs - a_uu * us + f1
        b5 = a_vur * us * rs - a_vv * vs + f2
        b6 = a_ruv * us * vs - a_rr * rs + f3
        # stage 3 (same stage time as stage 2)
        ps, us, vs, rs = psi + h2 * b3, u + h2 * b4, v + h2 * b5, r + h2 * b6
        c, s = cos(ps), sin(ps)
        if current is not None:
            f1 = f1m + d11 * (c * cx + s * cy)
            f2 = f2m + d22 * (c * cy - s * cx)
        e1, e2, e3 = us * c - vs * s, us * s + vs * c, rs
        e4 = a_uvr * vs * rs - a_uu * us + f1
        e5 = a_vur * us * rs - a_vv * vs + f2
        e6 = a_ruv * us * vs - a_rr * rs + f3
        # stage 4
        ps, us, vs, rs = psi + dt * e3, u + dt * e4, v + dt * e5, r + dt * e6
        c, s = cos(ps), sin(ps)
        f1, f2, f3 = fu[j + 2], fv[j + 2], fr[j + 2]
        if current is not None:
            cx, cy = current[j + 2]
            f1 += d11 * (c * cx + s * cy)
            f2 += d22 * (c * cy - s * cx)
        g1, g2, g3 = us * c - vs * s, us * s + vs * c, rs
        g4 = a_uvr * vs * rs - a_uu * us + f1
        g5 = a_vur * us * rs - a_vv * vs + f2
        g6 = a_ruv * us * vs - a_rr * rs + f3
        x += h6 * (a1 + 2.0 * (b1 + e1) + g1)
        y += h6 * (a2 + 2.0 * (b2 + e2) + g2)
        psi += h6 * (a3 + 2.0 * (b3 + e3) + g3)
        u += h6 * (a4 + 2.0 * (b4 + e4) + g4)
        v += h6 * (a5 + 2.0 * (b5 + e5) + g5)
        r += h6 * (a6 + 2.0 * (b6 + e6) + g6)
    return [x, y, psi, u, v, r]


class PlantSimulator:
    """The AUV plant: state, disturbance and a zero-order-hold step over one control period.

    Args:
        params: plant parameters.
        initial_state: ``[x, y, psi, u, v, r]`` at ``t0``.
        disturbance: environmental disturbance model (default calm water).
        dt: integration step (s).
        limits: divergence bounds.
        t0: initial time (s).

    """

    def __init__(
        self,
        params: PlantParams,
        initial_state: FloatArray | list[float],
        disturbance: Disturbance | None = None,
        dt: float = 0.001,
        limits: DivergenceLimits | None = None,
        t0: float = 0.0,
    ) -> None:
        x0 = np.asarray(initial_state, dtype=float)
        if x0.shape != (6,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial_state must be 6 finite numbers [x,y,psi,u,v,r], got {x0!r}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        self.params = params
        self.dt = float(dt)
        self.dt_ns = period_ns(dt, "plant dt")
        self.limits = limits or DivergenceLimits()
        self.disturbance: Disturbance = disturbance or NoDisturbance()
        self._x0 = x0.copy()
        self._last_period, self._last_n = -1.0, 0
        self._t0_ns = to_ns(t0)
        self.reset()

    def reset(self) -> None:
        """Back to the initial state, time and disturbance state."""
        self._state = [float(v) for v in self._x0]
        self.t_ns = self._t0_ns
        self.t = seconds(self.t_ns)
        self._steps = 0
        self.disturbance.reset()
        self.last_disturbance = np.zeros(3)
        # disturbance samples at half steps [chunk_start, chunk_start + len), see _disturbance
        self._chunk_start = 0
        self._chunk_forces: list[list[float]] = []
        self._chunk_current: list[list[float]] | None = None

    @property
    def state(self) -> FloatArray:
        """Current ``[x, y, psi, u, v, r]`` (a copy)."""
        return np.array(self._state)

    def state_list(self) -> list[float]:
        """Current state as a list of floats (a copy; cheaper than :attr:`state` per sample)."""
        return list(self._state)

    def substeps(self, period: float) -> int:
        """Number of RK4 steps per control period; the period must be a multiple of ``dt``."""
        if period == self._last_period:
            return self._last_n
        n = round(period / self.dt)
        if n < 1 or to_ns(period) != n * self.dt_ns:
            raise ValueError(
                f"control period {period} s must be a positive integer multiple of dt {self.dt} s"
            )
        self._last_period, self._last_n = period, n
        return n

    def step(self, tau: FloatArray | tuple[float, float], period: float) -> None:
        """Hold ``tau`` for ``period`` seconds and integrate (read the result from :attr:`state`).

        Raises:
            ValueError: if ``tau`` is not finite (nothing non-finite reaches the plant).
            SimulationDiverged: if the new state is non-finite or beyond ``limits``.

        """
        tau_u, tau_r = float(tau[0]), float(tau[1])
        if not (math.isfinite(tau_u) and math.isfinite(tau_r)):
            raise ValueError(f"non-finite tau refused by the plant: {tau_u!r}, {tau_r!r}")
        n = self.substeps(period)
        t0 = self.t
        forces, current = self._disturbance(2 * self._steps, 2 * n + 1)
        self.last_disturbance = self._body_disturbance(
            forces[0], None if current is None else current[0], self._state[2]
        )
        try:
            new = _rk4_period(
                self._state,
                tau_u,
                tau_r,
                forces,
                current,
                self.dt,
                n,
                self.params,
            )
        except (ValueError, OverflowError) as exc:  # math.cos(inf), float overflow
            raise SimulationDiverged(
                t0,
                f"RK4 overflowed ({exc}) under tau=[{tau_u:.6g}, {tau_r:.6g}] "
                f"in the control period starting at t={t0:.4f} s",
                self.state,
            ) from None
        self._steps += n
        self.t_ns = self._t0_ns + self._steps * self.dt_ns
        self.t = seconds(self.t_ns)
        lim = self.limits
        x, y, _, u, v, r = new
        # one comparison chain for the common case; NaN fails every comparison
        if not (
            abs(u) <= lim.max_speed
            and abs(v) <= lim.max_speed
            and abs(r) <= lim.max_yaw_rate
            and abs(x) <= lim.max_position
            and abs(y) <= lim.max_position
            and abs(new[2]) < math.inf
        ):
            self._check(new, t0, tau_u, tau_r)
        self._state = new

    CHUNK_PERIODS = 200

    def _disturbance(
        self, first: int, count: int
    ) -> tuple[list[list[float]], list[list[float]] | None]:
        """Disturbance at half-step indices ``first .. first + count - 1`` (``t = t0 + i dt/2``).

        Sampled vectorised for :attr:`CHUNK_PERIODS` periods at a time: one numpy call per chunk
        instead of one per period (the per-period call cost more than the integration).
        """
        end = self._chunk_start + len(self._chunk_forces)
        if first < self._chunk_start or first + count > end:
            size = max(count, (count - 1) * self.CHUNK_PERIODS + 1)
            times = seconds(self._t0_ns) + 0.5 * self.dt * np.arange(first, first + size)
            forces, current = self.disturbance.sample(times)
            self._chunk_start = first
            self._chunk_forces = forces.tolist()
            self._chunk_current = None if current is None else current.tolist()
        i = first - self._chunk_start
        cur = self._chunk_current
        return self._chunk_forces[i : i + count], None if cur is None else cur[i : i + count]

    def _body_disturbance(
        self, force: list[float], current: list[float] | None, psi: float
    ) -> FloatArray:
        if current is None:
            return np.array(force)
        c, s = math.cos(psi), math.sin(psi)
        p = self.params
        return np.array(
            [
                force[0] + p.d11 * (c * current[0] + s * current[1]),
                force[1] + p.d22 * (-s * current[0] + c * current[1]),
                force[2],
            ]
        )

    def _check(self, new: list[float], t0: float, tau_u: float, tau_r: float) -> None:
        lim = self.limits
        reason = None
        if not all(math.isfinite(v) for v in new):
            bad = [n for n, v in zip(STATE_NAMES, new, strict=True) if not math.isfinite(v)]
            reason = f"non-finite state ({', '.join(bad)})"
        elif max(abs(new[3]), abs(new[4])) > lim.max_speed:
            reason = f"speed beyond {lim.max_speed} m/s"
        elif abs(new[5]) > lim.max_yaw_rate:
            reason = f"yaw rate beyond {lim.max_yaw_rate} rad/s"
        elif max(abs(new[0]), abs(new[1])) > lim.max_position:
            reason = f"position beyond {lim.max_position} m"
        if reason is not None:
            raise SimulationDiverged(
                self.t,
                f"{reason} under tau=[{tau_u:.6g}, {tau_r:.6g}] "
                f"during the control period starting at t={t0:.4f} s",
                np.array(new),
            )
