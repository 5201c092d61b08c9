"""Fixed-step RK4 plant simulator with zero-order-hold input and divergence detection.

The inner loop is written on Python floats on purpose: for a 6-state model, numpy's per-call
overhead is larger than the arithmetic, and this loop is the largest part of the run time
(``auv-ftc bench sim --breakdown``). The disturbance is sampled vectorised, a chunk of steps at a
time, into flat lists the loop walks. :func:`auv_plant_sim.model.state_derivative` is the
readable reference it is tested against.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_msgs_py.contract import NAV_SIGNALS
from auv_msgs_py.errors import SimulationDiverged
from auv_msgs_py.hull import Hull
from auv_msgs_py.params import param
from auv_msgs_py.state import STATE_NAMES
from auv_msgs_py.timebase import period_ns, seconds, to_ns, whole_steps
from auv_plant_sim.disturbances import Disturbance, NoDisturbance
from auv_plant_sim.navigation import NavigationModel, NavigationSpec
from auv_plant_sim.vehicle import ActuatorFault, Vehicle, VehicleModel, rk4_vehicle_period

FloatArray = NDArray[np.float64]


DEFAULT_DT = 0.001  # s, the RK4 step of Section IV's runs
# |lambda| dt where RK4's stability region meets the negative real axis (the root of
# x^3 - 4 x^2 + 12 x - 24 = 0): a decay faster than RK4_STABILITY / dt grows instead
RK4_STABILITY = 2.785


def rk4_max_step(rate: complex) -> float:
    """The largest step (s) at which RK4 integrates ``x' = -rate x`` without growth:
    ``2.785 / rate`` for a real rate, down to ``2.61 / |rate|`` for a complex one; ``inf`` for
    none. ``rate`` is a decay (its real part >= 0; rounding below 0 counts as 0).
    """
    rate = complex(max(rate.real, 0.0), rate.imag)
    if abs(rate) < 1e-12:
        return math.inf

    def grows(h: float) -> bool:
        z = -rate * h
        return abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))) > 1.0

    lo, hi = 0.0, 2.83 / abs(rate)  # no ray of the left half-plane leaves the region later
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if grows(mid) else (mid, hi)
    return lo


@dataclass(frozen=True)
class PlantRate:
    """A rate of the plant's dynamics and where it comes from, in a file's terms.

    Attributes:
        value: the rate (1/s; an eigenvalue of ``M^-1 D``).
        dof: ``surge``, ``sway`` or ``yaw``.
        inertia: the inertia it is over, its keys and value (``hydro.inertia_z -
            hydro.N_rdot = 1e-12 kg m^2``).
        damping: the damping, its key and value (``hydro.N_r = -50 kg m^2/s``).
        larger: the keys whose increase slows it (the inertia's).
        smaller: the keys whose decrease slows it (the damping's).

    """

    value: complex
    dof: str
    inertia: str
    damping: str
    larger: str
    smaller: str


def check_rates(rates: Iterable[PlantRate], dt: float, where: str) -> None:
    """Refuse a plant whose fastest rate RK4 at ``dt`` cannot integrate (it would grow where the
    physics decays: the run diverges within steps), once, before anything runs.

    Raises:
        ValueError: ``where``, the rate, its cause, RK4's limit at ``dt`` and what to change.

    """
    steps = [(rk4_max_step(r.value), r) for r in rates]
    if not steps:
        return
    step, r = min(steps, key=lambda s: s[0])
    if dt <= step:
        return
    bound = abs(r.value) * step  # |lambda| dt at the edge: RK4_STABILITY for a real rate
    raise ValueError(
        f"{where}: RK4 at plant.dt = {dt:g} s cannot integrate it: its fastest rate, in "
        f"{r.dof} (the linear damping {r.damping} over the inertia {r.inertia}: the largest "
        f"|eigenvalue| of M^-1 D), is {abs(r.value):.4g} s^-1, and RK4 at that dt is stable up "
        f"to {bound / dt:.4g} s^-1 (|lambda| dt < {bound:.4g}); give a larger "
        f"inertia ({r.larger}), a smaller damping ({r.smaller}) or a plant.dt of at most "
        f"{step:.3g} s"
    )


@dataclass(frozen=True)
class DivergenceLimits:
    """Bounds past which the plant state is treated as diverged (not physically meaningful)."""

    max_speed: float = param(100.0, "divergence bound on |u|, |v|", unit="m/s", read_only=True)
    max_yaw_rate: float = param(20.0, "divergence bound on |r|", unit="rad/s", read_only=True)
    max_position: float = param(1.0e6, "divergence bound on |x|, |y|", unit="m", read_only=True)


def rk4_period(
    state: Sequence[Any],
    tau_u: Any,
    tau_r: Any,
    forcing: Iterable[Any],
    current: Iterable[Any] | None,
    dt: float,
    p: Hull,
    cos: Callable[[Any], Any] = math.cos,
    sin: Callable[[Any], Any] = math.sin,
) -> list[Any]:
    """Integrate RK4 steps of eqs. (1)-(3) with ``tau`` held (zero-order hold) over one period.

    Written once for one plant (floats, ``math.cos``/``math.sin``) and for a batch of plants
    (``(n,)`` arrays over the runs, ``numpy.cos``/``numpy.sin``: the same operations in the same
    order, so a run of a batch follows its single run to the bit; numpy's ``cos``/``sin`` return
    ``math``'s bits here).

    ``forcing`` yields the disturbance forces divided by the inertia and multiplied by ``dt/2``
    at the half steps ``t0 + j dt/2``, j = 0..2n, flat (``fu, fv, fr`` per half step, each a
    float or an array over the runs); ``current`` the current ``c_x, c_y`` at the same times,
    flat, or ``None`` in still water. The velocity stages are kept pre-multiplied by ``dt/2``,
    which saves the products of the stage updates; the four stages are written out by hand
    because a helper call per stage costs more than its arithmetic. No value is updated in place
    (``x = x + ...``), so the arrays of a batch's state are never aliased.
    """
    x, y, psi, u, v, r = state
    h = 0.5 * dt
    im11, im22, im33 = h / p.m11, h / p.m22, h / p.m33
    # eqs. (2)-(3) divided through by the inertia, times dt/2: u' dt/2 = a_uvr v r - a_uu u + ...
    a_uvr, a_uu = p.m22 * im11, p.d11 * im11
    a_vur, a_vv = -p.m11 * im22, p.d22 * im22
    a_ruv, a_rr = (p.m11 - p.m22) * im33, p.d33 * im33
    tu, tr = tau_u * im11, tau_r * im33  # tau is held over the period
    d11, d22 = p.d11 * im11, p.d22 * im22  # damping of the current (relative velocity)
    h6, third = dt / 6.0, 1.0 / 3.0
    # walk the half steps; a step's last stage time is the next step's first
    fit = iter(forcing)
    fu0, fv0, fr0 = next(fit), next(fit), next(fit)
    cur = current is not None
    if current is not None:
        cit = iter(current)
        cx0, cy0 = next(cit), next(cit)
        cpairs = zip(cit, cit, cit, cit, strict=True)
    for fum, fvm, frm, fu1, fv1, fr1 in zip(fit, fit, fit, fit, fit, fit, strict=True):
        if cur:
            cxm, cym, cx1, cy1 = next(cpairs)
        # du, dv, dr: the stage derivatives of u, v, r times dt/2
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
            g1m, g2m = g1, g2  # stage 3 shares the stage time, not the heading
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


def current_damping(
    fu: Any,
    fv: Any,
    fr: Any,
    cx: Any,
    cy: Any,
    psi: Any,
    p: Hull,
    cos: Callable[[Any], Any] = math.cos,
    sin: Callable[[Any], Any] = math.sin,
) -> tuple[Any, Any, Any]:
    """The body-frame disturbance of forces ``fu, fv, fr`` plus the current ``(cx, cy)``'s
    damping of the relative velocity at heading ``psi`` (what :func:`rk4_period` applies at its
    first stage, unscaled); floats or arrays over runs, as :func:`rk4_period`.
    """
    c, s = cos(psi), sin(psi)
    return fu + p.d11 * (c * cx + s * cy), fv + p.d22 * (c * cy - s * cx), fr


class PlantSimulator:
    """The AUV plant: state, disturbance and a zero-order-hold step over one control period.

    Args:
        params: the paper's hull, eqs. (2)-(3).
        initial_state: ``[x, y, psi, u, v, r]`` at ``t0``.
        disturbance: environmental disturbance model (default calm water).
        dt: integration step (s).
        limits: divergence bounds.
        t0: initial time (s).
        vehicle: a vehicle in Fossen's form with its actuators
            (:mod:`auv_plant_sim.vehicle`) in place of ``params``; ``None``, or one that is
            the paper's model, runs eqs. (2)-(3) with :func:`rk4_period` as always.

    """

    def __init__(
        self,
        params: Hull,
        initial_state: FloatArray | list[float],
        disturbance: Disturbance | None = None,
        dt: float = DEFAULT_DT,
        limits: DivergenceLimits | None = None,
        t0: float = 0.0,
        vehicle: Vehicle | None = None,
        navigation: NavigationSpec | None = None,
    ) -> None:
        x0 = np.asarray(initial_state, dtype=float)
        if x0.shape != (6,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial_state must be 6 finite numbers [x,y,psi,u,v,r], got {x0!r}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        self.params = params
        self.dt = float(dt)
        self.dt_ns = period_ns(dt, "plant dt")
        self.vehicle = vehicle
        general = vehicle is not None and not vehicle.is_paper_model()
        self.model = VehicleModel([vehicle], self.dt) if general and vehicle else None
        # the forcing's layout: eqs. (2)-(3) take forces over inertia times dt/2, the vehicle N
        h = 0.5 * self.dt
        self._force_scale = (
            np.ones(3) if self.model else h / np.array([params.m11, params.m22, params.m33])
        )
        self.limits = limits or DivergenceLimits()
        self.disturbance: Disturbance = disturbance or NoDisturbance()
        # what the controller reads (navigation.py): none for the truth, as before it existed
        self.navigation_spec = None if navigation is None or navigation.is_perfect() else navigation
        self.navigation: NavigationModel | None = None  # built for the control period
        self._x0 = x0.copy()
        self._last_period, self._last_n = -1.0, 0
        self._t0_ns = to_ns(t0)
        self.reset()

    @property
    def t0_ns(self) -> int:
        """The time a :meth:`reset` returns to (ns)."""
        return self._t0_ns

    @property
    def initial_state(self) -> FloatArray:
        """The state ``[x, y, psi, u, v, r]`` a :meth:`reset` returns to (a copy)."""
        return self._x0.copy()

    def reset(self) -> None:
        """Back to the initial state, time and disturbance state."""
        self._state = [float(v) for v in self._x0]
        self.t_ns = self._t0_ns
        self.t = seconds(self.t_ns)
        self._steps = 0
        self.disturbance.reset()
        self.last_disturbance = (0.0, 0.0, 0.0)
        # disturbance of the RK4 steps [chunk_start, chunk_start + chunk_steps), see _forcing
        self._chunk_start, self._chunk_steps = 0, 0
        self._chunk_forcing: list[float] = []
        self._chunk_current: list[float] | None = None
        self._chunk_body: tuple[FloatArray, FloatArray | None] = (np.zeros((0, 3)), None)
        if self.model is not None:
            self.model.reset()
        if self.navigation is not None:
            self.navigation.reset()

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
        n = whole_steps(period, self.dt)
        if not n:
            raise ValueError(
                f"control period {period} s must be a positive integer multiple of dt {self.dt} s"
            )
        self._last_period, self._last_n = period, n
        if self.navigation_spec is not None:
            self.navigation = NavigationModel([self.navigation_spec], period)
        return n

    def navigation_signals(self) -> list[str]:
        """The run record's measured state, ``nav_x ... nav_r`` (none for the truth)."""
        return [] if self.navigation_spec is None else list(NAV_SIGNALS)

    def set_navigation(self, spec: NavigationSpec, k: int) -> None:
        """Another navigation error from control sample ``k`` on (a live change: the model's
        state and generator go on). The run must have one: a run of the truth has no model
        and reads no measurement.
        """
        if self.navigation is None:
            raise ValueError(
                "this run reads the truth (no navigation model): start it with a navigation "
                "error to change one live (docs/navigation.md)"
            )
        self.navigation_spec = spec
        self.navigation.set_specs([spec], k)

    def measure(self, k: int, state: Sequence[float]) -> list[float]:
        """What the controller reads at control sample ``k`` (after :meth:`substeps`)."""
        assert self.navigation is not None, "measure() needs a navigation model and substeps()"
        return [float(v[0]) for v in self.navigation.measure(k, self.t, state)]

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
        forcing, current = self._forcing(self._steps, n)
        self.last_disturbance = self._body_disturbance(self._steps, self._state[2])
        try:
            if self.model is None:
                new = rk4_period(self._state, tau_u, tau_r, forcing, current, self.dt, self.params)
            else:
                self.model.allocate(tau_u, tau_r, self._state[3])
                new = rk4_vehicle_period(self._state, self.model, forcing, current, t0, n)
        except (ValueError, OverflowError) as exc:  # math.cos(inf), float overflow
            raise SimulationDiverged(
                t0,
                f"RK4 overflowed ({exc}) under tau=[{tau_u:.6g}, {tau_r:.6g}] "
                f"in the control period starting at t={t0:.4f} s",
                self._state,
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

    def set_actuator_faults(self, faults: Sequence[ActuatorFault]) -> None:
        """Each actuator's fault (:attr:`Vehicle.actuators`' order), from the next step on.

        Raises:
            ValueError: a fault for a plant without actuators, or not one per actuator.

        """
        if self.model is None or self.vehicle is None:
            if any(f.mode != "none" for f in faults):
                raise ValueError("this vehicle has no actuators to fail (ideal actuators)")
            return
        if len(faults) != len(self.vehicle.actuators):
            raise ValueError(f"one fault per actuator: {len(self.vehicle.actuators)}")
        self.model.faults = tuple(faults)

    def actuator_signals(self) -> list[str]:
        """The names of :meth:`actuator_record`'s values (:meth:`Vehicle.signal_names`)."""
        return [] if self.model is None or self.vehicle is None else self.vehicle.signal_names()

    def actuator_record(self) -> list[float]:
        """The actuator signals of the last step (:meth:`Vehicle.signal_names`; none without
        actuators).
        """
        return [] if self.model is None else [float(v) for v in self.model.record()]

    CHUNK_STEPS = 2000

    def _forcing(self, first: int, count: int) -> tuple[list[float], list[float] | None]:
        """Forcing of RK4 steps ``first .. first + count - 1`` in :func:`rk4_period`'s layout.

        The disturbance is sampled vectorised at the half steps of :attr:`CHUNK_STEPS` steps at
        a time (a numpy call per period cost more than the integration), into flat lists: one
        list object per chunk keeps the garbage collector out of the loop.
        """
        k = first - self._chunk_start
        if k < 0 or k + count > self._chunk_steps:
            steps = max(count, self.CHUNK_STEPS)
            half = 0.5 * self.dt
            half_steps = np.arange(2 * first, 2 * (first + steps) + 1, dtype=np.float64)
            times = seconds(self._t0_ns) + half * half_steps
            forces, current = self.disturbance.sample(times)
            scaled = forces * self._force_scale
            self._chunk_start, self._chunk_steps, k = first, steps, 0
            self._chunk_forcing = scaled.ravel().tolist()
            self._chunk_current = None if current is None else current.ravel().tolist()
            self._chunk_body = forces[::2], None if current is None else current[::2]
        forcing = self._chunk_forcing[6 * k : 6 * (k + count) + 3]
        cur = self._chunk_current
        return forcing, None if cur is None else cur[4 * k : 4 * (k + count) + 2]

    def _body_disturbance(self, step: int, psi: float) -> tuple[float, float, float]:
        """Body-frame disturbance at the start of ``step``: the forces plus the current's damping
        of the relative velocity (:func:`current_damping`).
        """
        forces, current = self._chunk_body
        k = step - self._chunk_start
        fu, fv, fr = forces[k].tolist()
        if current is None:
            return fu, fv, fr
        if self.model is not None:  # a vehicle's current acts through its relative velocity
            return fu, fv, fr
        cx, cy = current[k].tolist()
        return current_damping(fu, fv, fr, cx, cy, psi, self.params)

    def _check(self, new: list[float], t0: float, tau_u: float, tau_r: float) -> None:
        reason = limit_violation(new, self.limits)
        if reason is not None:
            raise SimulationDiverged(self.t, period_detail(reason, tau_u, tau_r, t0), new)


def limit_violation(state: Sequence[float], lim: DivergenceLimits) -> str | None:
    """Which bound a new state breaks, in words (``None`` when it is inside them)."""
    if not all(math.isfinite(v) for v in state):
        bad = [n for n, v in zip(STATE_NAMES, state, strict=True) if not math.isfinite(v)]
        return f"non-finite state ({', '.join(bad)})"
    if max(abs(state[3]), abs(state[4])) > lim.max_speed:
        return f"speed beyond {lim.max_speed} m/s"
    if abs(state[5]) > lim.max_yaw_rate:
        return f"yaw rate beyond {lim.max_yaw_rate} rad/s"
    if max(abs(state[0]), abs(state[1])) > lim.max_position:
        return f"position beyond {lim.max_position} m"
    return None


def period_detail(reason: str, tau_u: float, tau_r: float, t0: float) -> str:
    """The divergence reason with the input held over the period that produced it."""
    return (
        f"{reason} under tau=[{tau_u:.6g}, {tau_r:.6g}] "
        f"during the control period starting at t={t0:.4f} s"
    )
