"""Reference trajectories ``eta_d(t)`` with analytic first and second derivatives
(Assumption 3: ``eta_d``, ``eta_d'`` and ``eta_d''`` are available).

The analytic ones are written once against :class:`auv_ftc_ros.core.ops.Ops`: one run samples
them on floats; a batch of runs with different parameters samples one instance whose fields are
arrays over the runs (:mod:`auv_ftc_ros.core.batch.reference`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from auv_ftc_ros.core.ops import SCALAR, Ops
from auv_msgs_py.params import param

FloatArray = NDArray[np.float64]


class RefSample(NamedTuple):
    """``eta_d``, ``eta_d'``, ``eta_d''`` at one time (world frame, m, m/s, m/s^2).

    Pairs of floats, not arrays: a sample is built at every control step.
    """

    pos: tuple[float, float]
    vel: tuple[float, float]
    acc: tuple[float, float]


class Trajectory(Protocol):
    """A reference trajectory."""

    def sample(self, t: float) -> RefSample:
        """Position, velocity and acceleration at time ``t``."""

    @property
    def max_speed(self) -> float:
        """An upper bound of ``|eta_d'|`` (used to normalise the NN input)."""


@dataclass(frozen=True)
class Circle:
    """Section IV: ``x_d = cx + R sin(w t + phase)``, ``y_d = cy + R cos(w t + phase)``
    (clockwise in an ENU frame; R = 100 m, w = 0.02 pi rad/s in the paper).
    """

    radius: float = param(100.0, "circle radius R", unit="m", read_only=True)
    omega: float = param(0.02 * math.pi, "angular rate", unit="rad/s", read_only=True)
    center: tuple[float, float] = param((0.0, 0.0), "centre", unit="m", read_only=True)
    phase: float = param(0.0, "phase", unit="rad", read_only=True)

    def sample(self, t: float, ops: Ops = SCALAR) -> RefSample:
        """Analytic samples of the circle."""
        a = self.omega * t + self.phase
        s, c = ops.sin(a), ops.cos(a)
        r, w = self.radius, self.omega
        return RefSample(
            (self.center[0] + r * s, self.center[1] + r * c),
            (r * w * c, -r * w * s),
            (-r * w * w * s, -r * w * w * c),
        )

    @property
    def max_speed(self) -> float:
        """``R |w|``."""
        return abs(self.radius * self.omega)


@dataclass(frozen=True)
class StraightLine:
    """``eta_d = start + speed t [cos heading, sin heading]``."""

    start: tuple[float, float] = param((0.0, 0.0), "start point", unit="m", read_only=True)
    heading: float = param(0.0, "direction", unit="rad, ENU", read_only=True)
    speed: float = param(2.0, "speed", unit="m/s", read_only=True)

    def sample(self, t: float, ops: Ops = SCALAR) -> RefSample:
        """Constant velocity, zero acceleration."""
        dx, dy = self.speed * ops.cos(self.heading), self.speed * ops.sin(self.heading)
        return RefSample((self.start[0] + dx * t, self.start[1] + dy * t), (dx, dy), (0.0, 0.0))

    @property
    def max_speed(self) -> float:
        """``|speed|``."""
        return abs(self.speed)


@dataclass(frozen=True)
class Lemniscate:
    """Figure eight (lemniscate of Gerono): ``x_d = cx + A sin(w t)``,
    ``y_d = cy + (B/2) sin(2 w t)``.
    """

    a: float = param(100.0, "x amplitude", unit="m", read_only=True)
    b: float = param(60.0, "y amplitude", unit="m", read_only=True)
    omega: float = param(0.02 * math.pi, "rate", unit="rad/s", read_only=True)
    center: tuple[float, float] = param((0.0, 0.0), "centre", unit="m", read_only=True)

    def sample(self, t: float, ops: Ops = SCALAR) -> RefSample:
        """Analytic samples of the figure eight."""
        w, a, b = self.omega, self.a, self.b
        s1, c1 = ops.sin(w * t), ops.cos(w * t)
        s2, c2 = ops.sin(2 * w * t), ops.cos(2 * w * t)
        return RefSample(
            (self.center[0] + a * s1, self.center[1] + 0.5 * b * s2),
            (a * w * c1, b * w * c2),
            (-a * w * w * s1, -2.0 * b * w * w * s2),
        )

    @property
    def max_speed(self) -> float:
        """``w sqrt(A^2 + B^2)`` bounds the speed."""
        return abs(self.omega) * math.hypot(self.a, self.b)


@dataclass(frozen=True)
class WaypointPath:
    """C2 cubic spline through waypoints, rest to rest.

    Knot times follow the chord lengths at the nominal ``speed``; the end conditions are zero
    velocity (a clamped spline), so the path starts and ends at rest and holds the last waypoint.
    """

    # the parameter is trajectory.waypoints.points, flat: x0, y0, x1, y1, ... (node_params)
    waypoints: tuple[tuple[float, float], ...] = ((0.0, 0.0), (50.0, 0.0), (50.0, 50.0))
    speed: float = param(2.0, "nominal speed", unit="m/s", read_only=True)
    _knots: FloatArray = field(init=False, repr=False)
    _coef: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        pts = np.asarray(self.waypoints, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
            raise ValueError("waypoint path needs at least two (x, y) waypoints")
        if not (self.speed > 0.0 and math.isfinite(self.speed)):
            raise ValueError(f"waypoint path speed must be > 0, got {self.speed!r}")
        h = np.linalg.norm(np.diff(pts, axis=0), axis=1) / self.speed
        if np.any(h <= 0.0):
            raise ValueError("consecutive waypoints must differ")
        knots = np.concatenate([[0.0], np.cumsum(h)])
        n = len(pts)
        # clamped cubic spline: solve for the second derivatives M at the knots
        a = np.zeros((n, n))
        rhs = np.zeros((n, 2))
        a[0, 0], a[0, 1] = 2.0 * h[0], h[0]
        rhs[0] = 6.0 * ((pts[1] - pts[0]) / h[0])
        a[-1, -1], a[-1, -2] = 2.0 * h[-1], h[-1]
        rhs[-1] = -6.0 * ((pts[-1] - pts[-2]) / h[-1])
        for i in range(1, n - 1):
            a[i, i - 1], a[i, i], a[i, i + 1] = h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]
            rhs[i] = 6.0 * ((pts[i + 1] - pts[i]) / h[i] - (pts[i] - pts[i - 1]) / h[i - 1])
        m = np.linalg.solve(a, rhs)
        # per segment: p(s) = c0 + c1 s + c2 s^2 + c3 s^3, s = t - t_i
        coef = np.empty((n - 1, 4, 2))
        for i in range(n - 1):
            coef[i, 0] = pts[i]
            coef[i, 1] = (pts[i + 1] - pts[i]) / h[i] - h[i] * (2.0 * m[i] + m[i + 1]) / 6.0
            coef[i, 2] = m[i] / 2.0
            coef[i, 3] = (m[i + 1] - m[i]) / (6.0 * h[i])
        object.__setattr__(self, "_knots", knots)
        object.__setattr__(self, "_coef", coef)

    @property
    def duration(self) -> float:
        """Time of arrival at the last waypoint."""
        return float(self._knots[-1])

    def sample(self, t: float) -> RefSample:
        """Piecewise-cubic samples; holds the end points outside ``[0, duration]``."""
        rest = (0.0, 0.0)
        if t <= 0.0:
            return RefSample(_pair(self._coef[0, 0]), rest, rest)
        if t >= self.duration:
            c = self._coef[-1]
            s = self._knots[-1] - self._knots[-2]
            return RefSample(_pair(c[0] + c[1] * s + c[2] * s * s + c[3] * s**3), rest, rest)
        i = int(np.searchsorted(self._knots, t, side="right") - 1)
        c = self._coef[i]
        s = t - self._knots[i]
        return RefSample(
            _pair(c[0] + c[1] * s + c[2] * s * s + c[3] * s**3),
            _pair(c[1] + 2.0 * c[2] * s + 3.0 * c[3] * s * s),
            _pair(2.0 * c[2] + 6.0 * c[3] * s),
        )

    @property
    def max_speed(self) -> float:
        """Largest speed on a fine grid (the spline overshoots ``speed`` a little)."""
        ts = np.linspace(0.0, self.duration, 2001)
        return max(float(np.linalg.norm(self.sample(t).vel)) for t in ts)


def _pair(a: FloatArray) -> tuple[float, float]:
    return float(a[0]), float(a[1])


TRAJECTORY_TYPES = ("circle", "line", "lemniscate", "waypoints")
