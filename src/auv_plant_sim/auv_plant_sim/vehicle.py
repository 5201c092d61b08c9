"""A vehicle, not the law's own design model: Fossen's 3-DOF form with its actuators.

In the horizontal plane (surge ``u``, sway ``v``, yaw ``r``; the plant's FLU body and ENU world):

    M nu_r' + C(nu_r) nu_r + D(nu_r) nu_r = tau_act + tau_env,      nu_r = nu - nu_c

(Fossen 2021, eqs. 6.3 and 10.5; with an irrotational current constant in the world, ``nu_c' =
(r v_c, -r u_c, 0)`` in the body, so the state stays the velocity over ground ``nu``):

- ``M = M_RB + M_A``: the rigid body (``m``, ``I_z`` about the origin, ``x_g``) and the added mass
  (``X_udot``, ``Y_vdot``, ``Y_rdot = N_vdot``, ``N_rdot``), ``M_23 = m x_g - Y_rdot``;
- ``C = C_RB + C_A`` from ``M`` (Fossen's ``m2c``): the added-mass yaw row holds the Munk moment
  ``(X_udot - Y_vdot) u v``, kept unless the vehicle says ``munk: false`` (MSS and PVS zero it
  for their torpedoes);
- ``D``: linear (``X_u``, ``Y_v``, ``Y_r``, ``N_v``, ``N_r``), quadratic (``X_uu`` for
  ``X_u|u|``, ...) and lift (``Y_uv``, ``Y_ur``, ``N_uv``, ``N_ur``) terms in derivative
  notation: the force is the coefficient times its term (a dissipative coefficient is negative).

The paper's model, eqs. (2)-(3), is the special case ``x_g = Y_rdot = 0``, linear diagonal
damping, no lift: a vehicle of ideal actuators with those coefficients is the paper's plant,
which keeps its own integrator (:func:`auv_plant_sim.simulator.rk4_period`, bit for bit as
before); this module's integrator agrees with it to rounding (``test/test_vehicle.py``).

Actuators (:class:`Thruster`, :class:`Fin`) turn the generalized command ``(tau_u, tau_r)`` the
actuator channel delivers into ``tau_act``: an allocation (:meth:`VehicleModel.allocate`) gives
each actuator its set-point, a first-order lag discretised exactly at the plant's ``dt`` (and a
rate limit) moves its state (a propeller's shaft speed, a fin's angle), its fault acts on it
(:class:`ActuatorFault`), and its map gives its force: ``T = k n|n|`` (``k_forward``,
``k_reverse``), a fin ``u_r^2 delta`` times its lift coefficients. A vehicle without actuators
applies the command as it is (``tau_act = tau``: the paper's ideal actuators).

Everything here is arithmetic on floats for one plant and on ``(n,)`` arrays over the runs of a
batch (:mod:`auv_plant_sim.batch`), written once.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from auv_msgs_py.params import param

ACTUATOR_PARTS = ("setpoint", "state", "output")  # recorded per actuator
# the coefficient groups a campaign can scale as one (plant.vehicle.scale.GROUP)
INERTIA_FIELDS = ("mass", "inertia_z")
ADDED_MASS_FIELDS = ("X_udot", "Y_vdot", "Y_rdot", "N_vdot", "N_rdot")
LINEAR_DAMPING_FIELDS = ("X_u", "Y_v", "Y_r", "N_v", "N_r")
QUADRATIC_DAMPING_FIELDS = ("X_uu", "Y_vv", "Y_rr", "N_vv", "N_rr")
LIFT_FIELDS = ("Y_uv", "Y_ur", "N_uv", "N_ur")
SCALE_GROUPS = {
    "inertia": INERTIA_FIELDS,
    "added_mass": ADDED_MASS_FIELDS,
    "damping": LINEAR_DAMPING_FIELDS + QUADRATIC_DAMPING_FIELDS,
    "lift": LIFT_FIELDS,
}


@dataclass(frozen=True)
class Hydrodynamics:
    """The hull's coefficients (SI; derivative notation: force = coefficient x term)."""

    mass: float = param(200.0, "rigid-body mass m", unit="kg")
    inertia_z: float = param(80.0, "rigid-body yaw inertia I_z about the origin", unit="kg m^2")
    x_g: float = param(0.0, "centre of gravity ahead of the origin", unit="m")
    X_udot: float = param(0.0, "added mass in surge (<= 0)", unit="kg")
    Y_vdot: float = param(0.0, "added mass in sway (<= 0)", unit="kg")
    Y_rdot: float = param(0.0, "added sway force per yaw acceleration", unit="kg m")
    N_vdot: float = param(0.0, "added yaw moment per sway acceleration (= Y_rdot)", unit="kg m")
    N_rdot: float = param(0.0, "added mass in yaw (<= 0)", unit="kg m^2")
    X_u: float = param(0.0, "linear surge damping", unit="kg/s")
    Y_v: float = param(0.0, "linear sway damping", unit="kg/s")
    Y_r: float = param(0.0, "sway force per yaw rate", unit="kg m/s")
    N_v: float = param(0.0, "yaw moment per sway speed", unit="kg m/s")
    N_r: float = param(0.0, "linear yaw damping", unit="kg m^2/s")
    X_uu: float = param(0.0, "quadratic surge damping X_u|u|", unit="kg/m")
    Y_vv: float = param(0.0, "quadratic sway damping Y_v|v|", unit="kg/m")
    Y_rr: float = param(0.0, "cross-flow sway force Y_r|r|", unit="kg m")
    N_vv: float = param(0.0, "cross-flow yaw moment N_v|v|", unit="kg")
    N_rr: float = param(0.0, "quadratic yaw damping N_r|r|", unit="kg m^2")
    Y_uv: float = param(0.0, "body lift in sway Y_uv", unit="kg/m")
    Y_ur: float = param(0.0, "sway force per u r", unit="kg")
    N_uv: float = param(0.0, "yaw moment per u v (body lift)", unit="kg")
    N_ur: float = param(0.0, "yaw moment per u r", unit="kg m")


@dataclass(frozen=True)
class Thruster:
    """A propeller: thrust ``T = k n|n|`` along ``angle`` at ``(x, y)`` in the body."""

    name: str
    x: float = param(0.0, "position ahead of the origin", unit="m")
    y: float = param(0.0, "position to the left of the origin", unit="m")
    angle: float = param(0.0, "thrust direction from the body x axis", unit="rad")
    k_forward: float = param(1.0, "thrust coefficient for n > 0", unit="N s^2/rad^2")
    k_reverse: float = param(1.0, "thrust coefficient for n < 0", unit="N s^2/rad^2")
    n_max: float = param(100.0, "largest shaft speed forward", unit="rad/s")
    n_min: float = param(-100.0, "largest shaft speed in reverse (<= 0)", unit="rad/s")
    time_constant: float = param(0.1, "first-order lag of the shaft speed (0: none)", unit="s")
    rate_limit: float = param(math.inf, "largest shaft acceleration", unit="rad/s^2")


@dataclass(frozen=True)
class Fin:
    """A rudder or fin: force ``u_r^2 delta`` times its coefficients (none at rest)."""

    name: str
    lift_y: float = param(0.0, "sway force per u^2 delta (Y_uudelta)", unit="kg/(m rad)")
    lift_n: float = param(0.0, "yaw moment per u^2 delta (N_uudelta)", unit="kg/rad")
    drag_x: float = param(0.0, "surge drag per u^2 delta^2 (<= 0)", unit="kg/(m rad^2)")
    angle_max: float = param(0.35, "largest deflection", unit="rad")
    time_constant: float = param(0.1, "first-order lag of the angle (0: none)", unit="s")
    rate_limit: float = param(math.inf, "largest angle rate", unit="rad/s")


@dataclass(frozen=True)
class Vehicle:
    """A vehicle: its hull and its actuators (none: the paper's ideal actuators)."""

    name: str
    hydro: Hydrodynamics = field(default_factory=Hydrodynamics)
    thrusters: tuple[Thruster, ...] = ()
    fins: tuple[Fin, ...] = ()
    munk: bool = True  # keep the added-mass Munk moment in C_A's yaw row

    @property
    def actuators(self) -> tuple[Thruster | Fin, ...]:
        """Thrusters first, then fins: the order of every per-actuator parameter and signal."""
        return (*self.thrusters, *self.fins)

    def signal_names(self) -> list[str]:
        """The run record's actuator signals: ``act_NAME_setpoint``, ``_state``, ``_output``
        per actuator (rad/s and N for a thruster, rad for a fin), then ``alloc_scale``.
        """
        names = [f"act_{a.name}_{part}" for a in self.actuators for part in ACTUATOR_PARTS]
        return [*names, "alloc_scale"] if self.actuators else []

    def is_paper_model(self) -> bool:
        """Whether this is eqs. (2)-(3) with ideal actuators (the paper's integrator runs it)."""
        h = self.hydro
        zero = (
            "x_g", "Y_rdot", "N_vdot", "Y_r", "N_v", *QUADRATIC_DAMPING_FIELDS, *LIFT_FIELDS
        )  # fmt: skip
        return not self.actuators and self.munk and all(getattr(h, n) == 0.0 for n in zero)

    def top_speed(self) -> float | None:
        """The steady surge speed at full thrust ahead (m/s): the root of ``T_max = -X_u u -
        X_uu u^2``, ``T_max`` the thrusters' forward thrust along the body x axis; ``None``
        for ideal actuators (no thrust limit), ``inf`` without surge damping.
        """
        if not self.thrusters:
            return None
        thrust = sum(t.k_forward * t.n_max**2 * max(math.cos(t.angle), 0.0) for t in self.thrusters)
        a, b = -self.hydro.X_uu, -self.hydro.X_u  # a u^2 + b u = thrust, a, b >= 0
        if a > 0.0:
            return (-b + math.sqrt(b * b + 4.0 * a * thrust)) / (2.0 * a)
        return thrust / b if b > 0.0 else math.inf

    def scaled(self, scales: dict[str, float]) -> Vehicle:
        """The vehicle with each group of :data:`SCALE_GROUPS` multiplied by its factor."""
        changes: dict[str, float] = {}
        for group, factor in scales.items():
            for name in SCALE_GROUPS[group]:
                changes[name] = getattr(self.hydro, name) * factor
        return self if not changes else replace(self, hydro=replace(self.hydro, **changes))


def mass_matrix(h: Hydrodynamics) -> Any:
    """``M = M_RB + M_A`` (3 x 3: surge, sway, yaw), ``M_23 = m x_g - Y_rdot``."""
    return np.array(
        [
            [h.mass - h.X_udot, 0.0, 0.0],
            [0.0, h.mass - h.Y_vdot, h.mass * h.x_g - h.Y_rdot],
            [0.0, h.mass * h.x_g - h.N_vdot, h.inertia_z - h.N_rdot],
        ]
    )


def linear_rates(h: Hydrodynamics) -> list[tuple[complex, int]]:
    """The hull's rates at rest (1/s), the eigenvalues of ``M^-1 D_L`` (``D_L`` the linear
    damping), each with the degree of freedom it is mostly in (0 surge, 1 sway, 2 yaw). The
    quadratic and lift terms add rates that grow with the speed.
    """
    damping = -np.array([[h.X_u, 0.0, 0.0], [0.0, h.Y_v, h.Y_r], [0.0, h.N_v, h.N_r]])
    eig, vec = np.linalg.eig(np.linalg.solve(mass_matrix(h), damping))
    return [(complex(eig[k]), int(np.argmax(np.abs(vec[:, k])))) for k in range(len(eig))]


FAULT_MODES = ("none", "loe", "bias", "stuck", "dead")


@dataclass(frozen=True)
class ActuatorFault:
    """One actuator's fault (``actuator.NAME.fault.*``), acting from ``start``.

    ``loe``: the output times ``1 - loe``; ``bias``: the output plus ``bias`` (N for a thruster,
    rad for a fin); ``stuck``: the state (shaft speed, angle) frozen where it was when the fault
    began, or at ``stuck_value`` with ``stuck_hold`` off; ``dead``: no output.
    """

    mode: str = param("none", "none | loe | bias | stuck | dead", choices=FAULT_MODES)
    start: float = param(0.0, "when the fault begins", unit="s", lo=0.0)
    loe: float = param(0.5, "loss of effectiveness (mode loe)", lo=0.0, hi=1.0)
    bias: float = param(0.0, "added to the output (mode bias): N, or rad for a fin")
    stuck_hold: bool = param(True, "stuck where it was (else at stuck_value)")
    stuck_value: float = param(0.0, "the stuck state: rad/s, or rad for a fin")

    def onset_from(self, t: float) -> float | None:
        """The first time at or after ``t`` at which this fault acts (``None``: it never does)."""
        return None if self.mode == "none" else max(t, self.start)


HEALTHY_ACTUATOR = ActuatorFault()


def _sq(x: Any) -> Any:
    return x * abs(x)


class VehicleModel:
    """The integrator's view of a :class:`Vehicle`: ``M``, its inverse and the ``C``/``D``
    coefficients as plain numbers (floats, or ``(n,)`` arrays over a batch's runs), the
    actuators' parameters, the allocation, and the actuators' states.

    Args:
        vehicles: one vehicle (a single run) or the runs' vehicles (a batch: one structure,
            any coefficients); their actuators must match in kind and number.
        dt: the plant's integration step (s), at which the lags are discretised.

    """

    def __init__(self, vehicles: Sequence[Vehicle], dt: float, batch: bool = False) -> None:
        first = vehicles[0]
        kinds = [(len(v.thrusters), len(v.fins), v.munk) for v in vehicles]
        if any(k != kinds[0] for k in kinds):
            raise ValueError("the vehicles of a batch share their actuators' kinds and number")
        self.n = len(vehicles)
        self.batch = batch
        self.vehicle = first
        col = self._col

        def hyd(name: str) -> Any:
            return col([getattr(v.hydro, name) for v in vehicles])

        m, iz, xg = hyd("mass"), hyd("inertia_z"), hyd("x_g")
        self.m, self.mxg = m, m * xg
        self.a11, self.a22, self.a33 = -hyd("X_udot"), -hyd("Y_vdot"), -hyd("N_rdot")
        self.a23 = -hyd("Y_rdot")
        self.m11, self.m22, self.m33 = m + self.a11, m + self.a22, iz + self.a33
        self.m23 = self.mxg + self.a23
        # M^-1: surge apart, the sway-yaw block's 2 x 2 inverse
        det = self.m22 * self.m33 - self.m23 * self.m23
        self.i11 = 1.0 / self.m11
        self.i22, self.i23, self.i33 = self.m33 / det, -self.m23 / det, self.m22 / det
        self.munk = first.munk
        self.d = {name: hyd(name) for name in (*LINEAR_DAMPING_FIELDS, *QUADRATIC_DAMPING_FIELDS)}
        self.lift = {name: hyd(name) for name in LIFT_FIELDS}
        self.thrusters = [
            _stacked([v.thrusters[i] for v in vehicles], col) for i in range(len(first.thrusters))
        ]
        self.fins = [_stacked([v.fins[i] for v in vehicles], col) for i in range(len(first.fins))]
        geometry = {tuple((t.x, t.y, t.angle) for t in v.thrusters) for v in vehicles}
        if len(geometry) != 1:
            raise ValueError("the vehicles of a batch share their thrusters' positions and angles")
        for a, t in zip(self.thrusters, first.thrusters, strict=True):
            # the generalized force of one newton of thrust: surge, sway, yaw
            c, s = math.cos(t.angle), math.sin(t.angle)
            a["ex"], a["ey"], a["en"] = c, s, t.x * s - t.y * c
        self.dt = dt
        self.ideal = not first.actuators  # tau_act = tau: the paper's ideal actuators
        self._tau: tuple[Any, Any] = (0.0, 0.0)
        self._lags = [_lag(a["time_constant"], dt) for a in (*self.thrusters, *self.fins)]
        self._alloc = _thruster_allocation(first)
        self.faults: tuple[ActuatorFault, ...] = (HEALTHY_ACTUATOR,) * len(first.actuators)
        self.reset()

    def _col(self, values: list[float]) -> Any:
        return np.array(values, dtype=float) if self.batch else float(values[0])

    def reset(self) -> None:
        """Every actuator at rest (its fault kept: a fault is configuration); no set-point."""
        zero = np.zeros(self.n) if self.batch else 0.0
        count = len(self.thrusters) + len(self.fins)
        self.setpoint = [zero] * count
        self.state = [zero] * count
        self.output = [zero] * count
        self._held: list[Any] = [None] * count  # a stuck actuator's state, from its first step
        self.scale = zero + 1.0  # the allocation's scale (< 1: saturated, direction kept)

    def record(self) -> list[Any]:
        """The values of :meth:`Vehicle.signal_names` now (set-points of the last allocation,
        states and outputs of the last step).
        """
        if self.ideal:
            return []
        out: list[Any] = []
        for sp, x, y in zip(self.setpoint, self.state, self.output, strict=True):
            out += (sp, x, y)
        return [*out, self.scale]

    # --- allocation --------------------------------------------------------------------
    def allocate(self, tau_u: Any, tau_r: Any, u: Any) -> None:
        """Each actuator's set-point for the generalized command ``(tau_u, tau_r)`` at surge
        speed ``u``: the thrusters' pseudo-inverse (the thrust they can make, scaled as one so
        the direction of ``tau`` is kept) as shaft speeds through the thrust map's inverse; the
        fins take the yaw moment the thrusters cannot make (``delta = tau_r / (N_delta u^2)``,
        clipped at their limits: at rest they have none).
        """
        if self.ideal:
            self._tau = (tau_u, tau_r)
            return
        thrust = [p_u * tau_u + p_r * tau_r for p_u, p_r in self._alloc.rows]
        scale = 1.0 if not self.batch else np.ones(self.n)
        for t, a in zip(thrust, self.thrusters, strict=True):
            t_max, t_min = a["k_forward"] * a["n_max"] ** 2, -a["k_reverse"] * a["n_min"] ** 2
            room = _where(t > t_max, t_max / _nz(t), _where(t < t_min, t_min / _nz(t), 1.0))
            scale = _minimum(scale, room)
        self.scale = scale
        setpoints = []
        for t, a in zip(thrust, self.thrusters, strict=True):
            t = t * scale
            k = _where(t >= 0.0, a["k_forward"], a["k_reverse"])
            n = _copysign(_sqrt(abs(t) / k), t)
            setpoints.append(_clip(n, a["n_min"], a["n_max"]))
        if self.fins:
            yaw_left = tau_r if not self._alloc.yaw else 0.0 * tau_r
            authority = sum(f["lift_n"] for f in self.fins) * u * u
            delta = _where(abs(authority) > 1e-9, yaw_left / _nz(authority), 0.0)
            for f in self.fins:
                setpoints.append(_clip(delta, -f["angle_max"], f["angle_max"]))
        self.setpoint = setpoints

    # --- actuator dynamics and faults --------------------------------------------------
    def advance(self, t: float) -> tuple[Any, Any, Any, Any, Any, Any]:
        """Move every actuator one ``dt`` towards its set-point (the exact lag, then the rate
        limit), apply its fault at time ``t``, and return the thrusters' generalized force
        ``(X, Y, N)`` and the fins' coefficients of ``u_r^2`` ``(X, Y, N)`` over the step.
        """
        if self.ideal:
            return self._tau[0], 0.0, self._tau[1], 0.0, 0.0, 0.0
        states, outputs = [], []
        tx = ty = tn = fx = fy = fn = 0.0
        specs = (*self.thrusters, *self.fins)
        moving = zip(specs, self.setpoint, self.state, self._lags, self.faults, strict=True)
        for i, (a, sp, x, lag, fault) in enumerate(moving):
            new = sp + (x - sp) * lag
            rate = a["rate_limit"] * self.dt
            new = _clip(new, x - rate, x + rate)
            on = fault.mode != "none" and t >= fault.start
            if on and fault.mode == "stuck":
                if self._held[i] is None:
                    self._held[i] = x if fault.stuck_hold else x * 0.0 + fault.stuck_value
                new = self._held[i]
            elif self._held[i] is not None:
                self._held[i] = None  # released: the lag moves on from the stuck state
            states.append(new)
            if i < len(self.thrusters):
                out = _where(new >= 0.0, a["k_forward"], a["k_reverse"]) * _sq(new)
            else:
                out = new
            if on:
                if fault.mode == "loe":
                    out = out * (1.0 - fault.loe)
                elif fault.mode == "bias":
                    out = out + fault.bias
                elif fault.mode == "dead":
                    out = out * 0.0
            outputs.append(out)
            if i < len(self.thrusters):
                tx, ty, tn = tx + out * a["ex"], ty + out * a["ey"], tn + out * a["en"]
            else:
                fx = fx + a["drag_x"] * out * out
                fy, fn = fy + a["lift_y"] * out, fn + a["lift_n"] * out
        self.state, self.output = states, outputs
        return tx, ty, tn, fx, fy, fn

    # --- the hull ------------------------------------------------------------------------
    def accelerations(
        self,
        u: Any,
        v: Any,
        r: Any,
        uc: Any,
        vc: Any,
        act: tuple[Any, Any, Any, Any, Any, Any],
        env: tuple[Any, Any, Any],
    ) -> tuple[Any, Any, Any]:
        """``nu'`` at one RK4 stage: ``M^-1 (tau_act + tau_env - C(nu_r) nu_r - D(nu_r) nu_r)``
        plus the rotating current's ``nu_c'``; ``(uc, vc)`` the current in the body.
        """
        d, lf = self.d, self.lift
        ur, vr = u - uc, v - vc
        tx, ty, tn, fx, fy, fn = act
        uu = ur * ur
        fu = d["X_u"] * ur + d["X_uu"] * abs(ur) * ur + tx + fx * uu + env[0]
        fv = (
            d["Y_v"] * vr + d["Y_r"] * r + d["Y_vv"] * abs(vr) * vr + d["Y_rr"] * abs(r) * r
            + lf["Y_uv"] * ur * vr + lf["Y_ur"] * ur * r + ty + fy * uu + env[1]
        )  # fmt: skip
        fr = (
            d["N_v"] * vr + d["N_r"] * r + d["N_vv"] * abs(vr) * vr + d["N_rr"] * abs(r) * r
            + lf["N_uv"] * ur * vr + lf["N_ur"] * ur * r + tn + fn * uu + env[2]
        )  # fmt: skip
        # -C_RB(nu_r) nu_r
        fu = fu + self.m * vr * r + self.mxg * r * r
        fv = fv - self.m * ur * r
        fr = fr - self.mxg * ur * r
        # -C_A(nu_r) nu_r; its yaw row holds the Munk moment (a11 - a22) u v
        fu = fu + (self.a22 * vr + self.a23 * r) * r
        fv = fv - self.a11 * ur * r
        if self.munk:
            fr = fr - (self.a22 * vr + self.a23 * r) * ur + self.a11 * ur * vr
        du = self.i11 * fu + r * vc
        dv = self.i22 * fv + self.i23 * fr - r * uc
        dr = self.i23 * fv + self.i33 * fr
        return du, dv, dr


def _stacked(actuators: Sequence[Any], col: Callable[[list[float]], Any]) -> dict[str, Any]:
    """One actuator of every run: each numeric field a float (one run) or an array."""
    return {
        f.name: col([getattr(a, f.name) for a in actuators])
        for f in fields(actuators[0])
        if f.name != "name"
    }


def _lag(time_constant: Any, dt: float) -> Any:
    """``e^(-dt/T)`` (0 for no lag): ``x' = (x_c - x)/T`` discretised exactly under a held
    set-point.
    """
    tc = np.asarray(time_constant, dtype=float)
    out = np.where(tc > 0.0, np.exp(-dt / np.where(tc > 0.0, tc, 1.0)), 0.0)
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class _Allocation:
    rows: list[tuple[float, float]]  # per thruster: thrust per tau_u, per tau_r
    yaw: bool  # the thrusters make yaw moment (else the fins take it all)


def _thruster_allocation(v: Vehicle) -> _Allocation:
    """The thrusters' pseudo-inverse for ``(tau_u, tau_r)``: rows of ``pinv(B)``, ``B`` the
    thrusters' surge and yaw effectiveness (its sway row is not commanded: the vehicle is
    underactuated there).
    """
    if not v.thrusters:
        return _Allocation([], False)
    b = np.array(
        [[math.cos(t.angle) for t in v.thrusters],
         [t.x * math.sin(t.angle) - t.y * math.cos(t.angle) for t in v.thrusters]]
    )  # fmt: skip
    yaw = bool(np.linalg.matrix_rank(b, tol=1e-9) == 2)
    b = b if yaw else b[:1]
    # pinv = B^T (B B^T)^-1 for a B of full row rank: a symmetric layout gets rows symmetric to
    # the bit (an SVD's are not, and a last-bit asymmetry turns a straight run into a turn)
    p = b.T @ np.linalg.inv(b @ b.T)
    rows = [(float(p[i, 0]), float(p[i, 1]) if yaw else 0.0) for i in range(len(v.thrusters))]
    return _Allocation(rows, yaw)


# element-wise helpers for floats and arrays alike
def _where(c: Any, a: Any, b: Any) -> Any:
    if (
        isinstance(c, bool | np.bool_)
        and not isinstance(a, np.ndarray)
        and not isinstance(b, np.ndarray)
    ):
        return a if c else b
    return np.where(c, a, b)


def _nz(x: Any) -> Any:
    return _where(x == 0.0, 1.0, x)


def _minimum(a: Any, b: Any) -> Any:
    return (
        min(a, b)
        if not isinstance(a, np.ndarray) and not isinstance(b, np.ndarray)
        else (np.minimum(a, b))
    )


def _clip(x: Any, lo: Any, hi: Any) -> Any:
    if isinstance(x, np.ndarray) or isinstance(lo, np.ndarray) or isinstance(hi, np.ndarray):
        return np.minimum(np.maximum(x, lo), hi)
    return min(max(x, lo), hi)


def _sqrt(x: Any) -> Any:
    return np.sqrt(x) if isinstance(x, np.ndarray) else math.sqrt(x)


def _copysign(x: Any, s: Any) -> Any:
    return (
        np.copysign(x, s)
        if isinstance(x, np.ndarray) or isinstance(s, np.ndarray)
        else (math.copysign(x, s))
    )


def _stage(
    model: VehicleModel,
    ps: Any,
    us: Any,
    vs: Any,
    rs: Any,
    cur: Sequence[Any],
    env: Sequence[Any],
    act: tuple[Any, Any, Any, Any, Any, Any],
    cos: Callable[[Any], Any],
    sin: Callable[[Any], Any],
) -> tuple[Any, Any, Any, Any, Any, Any]:
    """The state's derivative at one RK4 stage: kinematics (1) and the hull's accelerations."""
    c, s = cos(ps), sin(ps)
    cx, cy = cur
    uc, vc = c * cx + s * cy, c * cy - s * cx  # the world current in the body
    du, dv, dr = model.accelerations(us, vs, rs, uc, vc, act, (env[0], env[1], env[2]))
    return us * c - vs * s, us * s + vs * c, rs, du, dv, dr


STILL = (0.0, 0.0)


def rk4_vehicle_period(
    state: Sequence[Any],
    model: VehicleModel,
    forces: Any,
    current: Any,
    t0: float,
    steps: int,
    cos: Callable[[Any], Any] = math.cos,
    sin: Callable[[Any], Any] = math.sin,
) -> list[Any]:
    """Integrate ``steps`` RK4 steps of the vehicle (kinematics (1) and the hull above), the
    actuators advancing once per step (at its start) and their thrust held over it.

    ``forces``: the environmental body forces ``(fu, fv, fr)`` at the half steps ``t0 + j dt/2``,
    j = 0..2 steps, flat (N, N, N m); ``current``: the world current ``(c_x, c_y)`` at the same
    times, flat, or ``None``. Floats for one plant, ``(n,)`` arrays for a batch.
    """
    x, y, psi, u, v, r = state
    dt = model.dt
    h, w = 0.5 * dt, dt / 6.0
    for k in range(steps):
        act = model.advance(t0 + k * dt)
        j, i = 6 * k, 4 * k
        e0, em, e1 = forces[j : j + 3], forces[j + 3 : j + 6], forces[j + 6 : j + 9]
        c0: Sequence[Any]
        cm: Sequence[Any]
        c1: Sequence[Any]
        if current is None:
            c0 = cm = c1 = STILL
        else:
            c0, cm, c1 = current[i : i + 2], current[i + 2 : i + 4], current[i + 4 : i + 6]
        k1 = _stage(model, psi, u, v, r, c0, e0, act, cos, sin)
        k2 = _stage(
            model, psi + h * k1[2], u + h * k1[3], v + h * k1[4], r + h * k1[5], cm, em, act,
            cos, sin,
        )  # fmt: skip
        k3 = _stage(
            model, psi + h * k2[2], u + h * k2[3], v + h * k2[4], r + h * k2[5], cm, em, act,
            cos, sin,
        )  # fmt: skip
        k4 = _stage(
            model, psi + dt * k3[2], u + dt * k3[3], v + dt * k3[4], r + dt * k3[5], c1, e1, act,
            cos, sin,
        )  # fmt: skip
        x = x + w * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
        y = y + w * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
        psi = psi + w * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
        u = u + w * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
        v = v + w * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4])
        r = r + w * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5])
    return [x, y, psi, u, v, r]
