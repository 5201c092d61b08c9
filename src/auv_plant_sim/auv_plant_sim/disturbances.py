"""Environmental disturbances acting on the plant.

A disturbance is a function of time only (it does not depend on the vehicle's state), so the
simulator samples it for many integrator stage times at once, vectorised. It returns body-frame
forces ``[d_eu, d_ev, d_er]`` and a world-frame current velocity ``[c_x, c_y]`` (or ``None`` in
still water, which spares the integrator the conversion). The current enters the plant through
the linear damping of the relative velocity, ``d = diag(d11, d22, 0) R(psi)^T c`` (added-mass
effects of a current are neglected, consistent with the linear model (2)-(3)); the integrator
does that conversion at each stage because it depends on the heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from auv_msgs_py.params import param

FloatArray = NDArray[np.float64]


class Disturbance(Protocol):
    """What the integrator asks of a disturbance model."""

    def reset(self) -> None:
        """Return to the initial condition (and the initial random state)."""

    def sample(self, times: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """Forces ``(n, 3)`` and current ``(n, 2)`` (or ``None``) at ``n`` increasing times."""


@dataclass
class NoDisturbance:
    """Calm water."""

    def reset(self) -> None:
        """Nothing to reset."""

    def sample(self, times: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """Zero forces, no current."""
        return np.zeros((len(times), 3)), None


@dataclass
class PaperSinusoids:
    """Section IV: ``d_eu = 10 + 1.8 sin(0.7t) + 1.2 sin(0.9t)`` N,
    ``d_ev = 5 + 0.4 sin(0.1t) + 0.2 cos(0.6t)`` N, ``d_er = 0``; ``scale`` multiplies all.
    """

    scale: float = param(1.0, "scale of the paper's sinusoids", read_only=True)

    def reset(self) -> None:
        """Deterministic in time: nothing to reset."""

    def sample(self, times: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """Evaluate the sinusoids."""
        t = np.asarray(times, dtype=float)
        forces = np.zeros((len(t), 3))
        forces[:, 0] = 10.0 + 1.8 * np.sin(0.7 * t) + 1.2 * np.sin(0.9 * t)
        forces[:, 1] = 5.0 + 0.4 * np.sin(0.1 * t) + 0.2 * np.cos(0.6 * t)
        return self.scale * forces, None


@dataclass
class GaussMarkovCurrent:
    """Constant plus first-order Gauss-Markov ocean current (Fossen 2021, sec. 8.3).

    Speed ``V = V0 + g`` with ``g' = -g / T + w``, discretised exactly on its own grid of step
    ``update_period`` (``g_{k+1} = e^{-h/T} g_k + sigma sqrt(1 - e^{-2h/T}) n_k``, ``sigma`` the
    stationary standard deviation, ``g_0 = 0``) and held in between; direction ``direction``
    (rad, world frame, counter-clockwise from x). The stream is a seeded PCG64 drawn in grid
    order, so a run is reproducible bit for bit whatever times are asked for.
    """

    mean_speed: float = param(0.5, "mean current speed", unit="m/s", read_only=True)
    direction: float = param(0.0, "current direction", unit="rad, ENU", read_only=True)
    sigma: float = param(0.1, "Gauss-Markov std", unit="m/s", lo=0.0, hi=1e3, read_only=True)
    time_constant: float = param(20.0, "Gauss-Markov time constant", unit="s", read_only=True)
    update_period: float = param(0.1, "Gauss-Markov grid", unit="s", read_only=True)
    seed: int = param(0, "random seed of the current", read_only=True)
    _g: list[float] = field(default_factory=list, init=False, repr=False)
    _rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (self.time_constant > 0.0 and self.update_period > 0.0 and self.sigma >= 0.0):
            raise ValueError(
                "Gauss-Markov current needs time_constant > 0, update_period > 0, sigma >= 0"
            )
        self.reset()

    def reset(self) -> None:
        """Restart the process at its mean and re-seed the generator."""
        self._rng = np.random.Generator(np.random.PCG64(self.seed))
        self._g = [0.0]

    def _extend(self, k_max: int) -> None:
        phi = math.exp(-self.update_period / self.time_constant)
        gain = self.sigma * math.sqrt(1.0 - phi * phi)
        n_new = k_max + 1 - len(self._g)
        if n_new <= 0:
            return
        noise = self._rng.standard_normal(n_new)
        g = self._g[-1]
        for w in noise:
            g = phi * g + gain * float(w)
            self._g.append(g)

    def sample(self, times: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """Current velocity on the held grid; no direct force."""
        t = np.asarray(times, dtype=float)
        k = np.floor(t / self.update_period + 1e-9).astype(int)
        if len(k) and k[-1] < 0:
            raise ValueError("Gauss-Markov current is defined for t >= 0")
        k = np.maximum(k, 0)
        self._extend(int(k.max(initial=0)))
        speed = self.mean_speed + np.asarray(self._g)[k]
        current = np.empty((len(t), 2))
        current[:, 0] = speed * math.cos(self.direction)
        current[:, 1] = speed * math.sin(self.direction)
        return np.zeros((len(t), 3)), current


DISTURBANCE_TYPES = ("none", "paper", "current")


def make_disturbance(
    kind: str,
    *,
    scale: float,
    mean_speed: float,
    direction: float,
    sigma: float,
    time_constant: float,
    update_period: float,
    seed: int,
) -> Disturbance:
    """Build a disturbance model by name (one of :data:`DISTURBANCE_TYPES`); the arguments of the
    other kinds are ignored.
    """
    if kind == "none":
        return NoDisturbance()
    if kind == "paper":
        return PaperSinusoids(scale=scale)
    if kind == "current":
        return GaussMarkovCurrent(mean_speed, direction, sigma, time_constant, update_period, seed)
    raise ValueError(f"unknown disturbance type {kind!r}; expected one of {DISTURBANCE_TYPES}")
