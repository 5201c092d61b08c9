"""What the controller sees: a model of a navigation solution's error between the plant's truth
and the controller (``plant.navigation.*``).

Per quantity the controller reads (``x, y, psi, u, v, r``), at each control sample ``k``:

1. the truth ``latency`` old (whole control samples, rounded), plus a Gauss-Markov bias
   (``b <- a b + sigma sqrt(1 - a^2) w``, ``a = exp(-Ts / bias_tau)``, stationary standard
   deviation ``bias_sigma``), white noise ``noise``, and with probability ``outlier`` an outlier
   of standard deviation ``outlier_size``;
2. delivered only at its update rate (``rate``; 0: every sample) and held in between; an update
   is lost with probability ``dropout``, and a loss lasts a geometric number of updates of mean
   ``dropout_burst`` (the last value held);
3. a scheduled fault (``fault.mode``, from ``fault.start`` for ``fault.duration``, 0: to the
   end): ``stuck`` (the value held), ``bias`` (plus ``fault.value``), ``drift`` (plus
   ``fault.value`` per second since the start), ``dropout`` (no update).

The heading is wrapped to ``(-pi, pi]``. This is the error of the solution a navigation system
delivers, not a model of each raw sensor, and no filter.

Every draw comes from the run's own generator (``default_rng(seed)``), in blocks of
:data:`DRAW_BLOCK` samples of a fixed number of draws per quantity, whatever the parameters
(changing one never shifts another's stream), so a run's measurements do not depend on the other
runs of its batch. One implementation on ``(n,)`` arrays over runs: the single-run plant uses
``n = 1``. The default (every quantity perfect, no fault) builds no model: the run is bit for
bit what it was before this module existed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_msgs_py.params import param
from auv_msgs_py.state import STATE_NAMES

FloatArray = NDArray[np.float64]
QUANTITIES = STATE_NAMES  # the controller's state, in its order
NAV_FAULT_MODES = ("none", "stuck", "bias", "drift", "dropout")
DRAW_BLOCK = 256  # samples of draws per refill (a constant of the stream)
NORMALS = 3  # per quantity and sample: bias, noise, outlier size
UNIFORMS = 3  # per quantity and sample: outlier, dropout, burst length


@dataclass(frozen=True)
class NavQuantity:
    """One quantity's measurement error (SI: m, rad, m/s, rad/s as the quantity)."""

    rate: float = param(0.0, "update rate (0: every control sample)", unit="Hz", lo=0.0)
    latency: float = param(0.0, "age of a delivered measurement", unit="s", lo=0.0, hi=10.0)
    noise: float = param(0.0, "white noise, standard deviation (the quantity's unit)", lo=0.0)
    bias_sigma: float = param(
        0.0, "Gauss-Markov bias, stationary standard deviation (the quantity's unit)", lo=0.0
    )
    bias_tau: float = param(600.0, "the bias's correlation time", unit="s", lo=0.01)
    dropout: float = param(0.0, "probability that an update is lost", lo=0.0, hi=1.0)
    dropout_burst: float = param(1.0, "mean length of a loss, in updates", lo=1.0)
    outlier: float = param(0.0, "probability that an update is an outlier", lo=0.0, hi=1.0)
    outlier_size: float = param(0.0, "an outlier's standard deviation", lo=0.0)

    def is_perfect(self) -> bool:
        """No error at all: the truth, every sample."""
        return (
            self.rate == 0.0
            and self.latency == 0.0
            and self.noise == 0.0
            and (self.bias_sigma == 0.0 and self.dropout == 0.0 and self.outlier == 0.0)
        )


@dataclass(frozen=True)
class NavFault:
    """A navigation fault of one quantity, scheduled."""

    mode: str = param("none", "none | stuck | bias | drift | dropout", choices=NAV_FAULT_MODES)
    start: float = param(0.0, "when it begins", unit="s", lo=0.0)
    duration: float = param(0.0, "how long (0: to the end)", unit="s", lo=0.0)
    value: float = param(0.0, "bias: the step; drift: its rate per second (the quantity's unit)")

    def active(self, t: float) -> bool:
        """Whether the fault acts at ``t``."""
        end = math.inf if self.duration == 0.0 else self.start + self.duration
        return self.mode != "none" and self.start <= t < end

    def onset_from(self, t: float) -> float | None:
        """The first time at or after ``t`` at which this fault acts (``None``: it never does,
        or its window has passed).
        """
        first = max(t, self.start)
        return first if self.active(first) else None


@dataclass(frozen=True)
class NavigationSpec:
    """Every quantity's error and fault, and the run's seed."""

    quantities: tuple[NavQuantity, ...] = field(default=(NavQuantity(),) * len(QUANTITIES))
    faults: tuple[NavFault, ...] = field(default=(NavFault(),) * len(QUANTITIES))
    seed: int = 0

    def is_perfect(self) -> bool:
        """The truth, unchanged: no model is built."""
        return all(q.is_perfect() for q in self.quantities) and all(
            f.mode == "none" for f in self.faults
        )


class NavigationModel:
    """Every run's navigation error, sample by sample (the module docstring).

    Args:
        specs: one per run (their quantities may differ; a batch shares the control period).
        control_period: ``Ts`` (s).

    """

    def __init__(self, specs: Sequence[NavigationSpec], control_period: float) -> None:
        self.n = len(specs)
        self.ts = control_period
        self.size = 0  # the ring's length, set by _configure
        self._configure(specs)
        self.reset()

    def _configure(self, specs: Sequence[NavigationSpec]) -> None:
        """The coefficients of ``specs`` (the state, generators included, is kept)."""
        n, q, control_period = self.n, len(QUANTITIES), self.ts
        self.specs = list(specs)

        def col(name: str) -> FloatArray:  # (q, n): one row per quantity
            return np.array([[getattr(s.quantities[i], name) for s in specs] for i in range(q)])

        self.noise, self.outlier, self.outlier_size = (
            col("noise"),
            col("outlier"),
            col("outlier_size"),
        )
        self.dropout, burst = col("dropout"), col("dropout_burst")
        # a loss's length in updates: 1 + floor(log U / log(1 - 1/L)), geometric of mean L
        with np.errstate(divide="ignore"):
            self.log_stay = np.where(burst > 1.0, np.log1p(-1.0 / np.maximum(burst, 1.0)), 0.0)
        tau, sigma = col("bias_tau"), col("bias_sigma")
        self.bias_a = np.exp(-control_period / tau)
        self.bias_s = sigma * np.sqrt(1.0 - self.bias_a**2)
        rate = col("rate")
        per = np.round(1.0 / (np.where(rate > 0.0, rate, 1.0) * control_period))
        self.period = np.where(rate > 0.0, np.maximum(1, per), 1).astype(np.int64)
        self.delay = np.round(col("latency") / control_period + 1e-9).astype(np.int64)
        size = int(self.delay.max()) + 1
        if size > self.size:  # the truth of the last samples, a longer ring for a longer delay
            self.ring = np.zeros((size, q, n))
            self.size = size
        # the heading is wrapped where it has an error (a true heading is wrapped already)
        j_psi = QUANTITIES.index("psi")
        self.psi_touched = np.array(
            [
                not (s.quantities[j_psi].is_perfect() and s.faults[j_psi].mode == "none")
                for s in specs
            ]
        )
        # the scheduled faults: (quantity, run, fault), only those that exist
        self.faults = [
            (j, i, f)
            for i, s in enumerate(specs)
            for j, f in enumerate(s.faults)
            if f.mode != "none"
        ]

    def set_specs(self, specs: Sequence[NavigationSpec], k: int) -> None:
        """New errors and faults from sample ``k`` on (a live change): the bias, the held
        values, the bursts and the generators go on; a longer latency than the ring holds
        reaches back to the samples it still has (older ones: the oldest it has).
        """
        if len(specs) != self.n:
            raise ValueError(f"{len(specs)} navigation specs for {self.n} runs")
        old, old_size = self.ring, self.size
        self._configure(specs)
        if self.size != old_size:  # re-seat the samples it had at their new places
            for m in range(max(0, k - old_size), k):
                self.ring[m % self.size] = old[m % old_size]
            for m in range(max(0, k - self.size), max(0, k - old_size)):
                self.ring[m % self.size] = old[(k - old_size) % old_size]

    def reset(self) -> None:
        """Back to the start: the generators too."""
        q = len(QUANTITIES)
        self.ring[:] = 0.0
        self.rngs = [np.random.default_rng(s.seed) for s in self.specs]
        self.bias = np.zeros((q, self.n))
        self.held = np.zeros((q, self.n))
        self.burst_left = np.zeros((q, self.n), dtype=np.int64)
        self.first = True
        self._z = self._u = np.zeros((0, q, self.n, 0))

    def _draws(self, k: int) -> tuple[FloatArray, FloatArray]:
        i = k % DRAW_BLOCK
        if i == 0 or not len(self._z):
            q = len(QUANTITIES)
            z = [r.standard_normal((DRAW_BLOCK, q, NORMALS)) for r in self.rngs]
            u = [r.random((DRAW_BLOCK, q, UNIFORMS)) for r in self.rngs]
            self._z, self._u = np.stack(z, axis=2), np.stack(u, axis=2)  # (block, q, n, d)
        return self._z[i], self._u[i]

    def measure(self, k: int, t: float, truth: Sequence[Any]) -> FloatArray:
        """What the controller reads at sample ``k`` (time ``t``): ``(6, n)``, the truth
        ``(x, y, psi, u, v, r)`` given as six ``(n,)`` arrays (or floats).
        """
        now = np.array([np.broadcast_to(np.asarray(v, dtype=float), (self.n,)) for v in truth])
        self.ring[k % self.size] = now
        z, u = self._draws(k)  # (q, n, 3) each
        idx = (k - np.minimum(self.delay, k)) % self.size  # before the start: the first truth
        q_i = np.arange(len(QUANTITIES))[:, None]
        delayed = self.ring[idx, q_i, np.arange(self.n)[None, :]]
        self.bias = self.bias_a * self.bias + self.bias_s * z[:, :, 0]
        value = delayed + self.bias + self.noise * z[:, :, 1]
        value = value + np.where(u[:, :, 0] < self.outlier, self.outlier_size * z[:, :, 2], 0.0)
        update = (k % self.period) == 0
        in_burst = self.burst_left > 0
        start = update & ~in_burst & (u[:, :, 1] < self.dropout)
        length = 1 + np.floor(np.log(np.maximum(u[:, :, 2], 1e-300)) / np.where(
            self.log_stay < 0.0, self.log_stay, -np.inf))  # fmt: skip
        self.burst_left = np.where(start, length.astype(np.int64), self.burst_left)
        lost = update & (self.burst_left > 0)
        self.burst_left = np.where(lost, self.burst_left - 1, self.burst_left)
        deliver = update & ~lost
        value, deliver = self._faults(t, value, deliver)
        # a delivered heading is wrapped once: a held one stays what it was, to the bit
        wrapped = np.arctan2(np.sin(value[2]), np.cos(value[2]))
        value[2] = np.where(self.psi_touched, wrapped, value[2])
        self.held = np.where(deliver | self.first, value, self.held)
        self.first = False
        return self.held.copy()

    def _faults(self, t: float, value: FloatArray, deliver: FloatArray) -> tuple[Any, Any]:
        for j, i, f in self.faults:
            if f.active(t):
                if f.mode in ("stuck", "dropout"):
                    deliver[j, i] = False
                elif f.mode == "bias":
                    value[j, i] += f.value
                else:  # drift
                    value[j, i] += f.value * (t - f.start)
        return value, deliver


def spec_from_values(get: Callable[[str], Any], seed: int) -> NavigationSpec:
    """A :class:`NavigationSpec` from ``Q.FIELD`` and ``Q.fault.FIELD`` values (``get(name)``:
    the plant's ``navigation.`` parameters without that prefix).
    """
    quantities = tuple(
        NavQuantity(**{f.name: get(f"{q}.{f.name}") for f in fields(NavQuantity)})
        for q in QUANTITIES
    )
    faults = tuple(
        NavFault(**{f.name: get(f"{q}.fault.{f.name}") for f in fields(NavFault)})
        for q in QUANTITIES
    )
    return NavigationSpec(quantities, faults, seed)


def _preset(**quantities: NavQuantity) -> tuple[NavQuantity, ...]:
    return tuple(quantities.get(q, NavQuantity()) for q in QUANTITIES)


DEG = math.pi / 180.0
# The error of a navigation solution, from published figures (docs/navigation.md, "Presets",
# gives each source and what is judgement):
# - nav_grade, an INS aided by a DVL: 0.1-0.2 % of the distance travelled (CEP) for a
#   ring-laser INS with a DVL of 0.5 % V +- 0.5 cm/s (Tang et al., Sensors 13(11), 2013): the
#   paper's 100 s run travels 630 m, so a position bias of about 0.5 m; the DVL's +-0.5 cm/s as
#   the velocity bias; heading and rates at the 0.01 deg level of a navigation-grade INS.
# - low_cost: an MEMS AHRS with magnetometer (heading 1.0 deg static, 2 deg RMS dynamic, up to
#   120 Hz: Xsens MTi/MTx manual MT0100P), the same DVL at 5 Hz losing bottom lock in bursts,
#   USBL fixes at 1 Hz, late by their acoustic travel (0.5 s is 750 m of slant range).
_INS_POSITION = NavQuantity(noise=0.05, bias_sigma=0.5, bias_tau=600.0, latency=0.01)
_INS_VELOCITY = NavQuantity(noise=0.003, bias_sigma=0.005, bias_tau=300.0, latency=0.01)
_USBL = NavQuantity(rate=1.0, latency=0.5, noise=1.0, outlier=0.02, outlier_size=10.0)
_DVL = NavQuantity(
    rate=5.0, latency=0.1, noise=0.02, bias_sigma=0.005, bias_tau=300.0, dropout=0.02,
    dropout_burst=10.0,
)  # fmt: skip
PRESETS: dict[str, tuple[NavQuantity, ...]] = {
    "perfect": _preset(),
    "nav_grade": _preset(
        x=_INS_POSITION,
        y=_INS_POSITION,
        psi=NavQuantity(noise=0.01 * DEG, bias_sigma=0.01 * DEG, bias_tau=600.0, latency=0.01),
        u=_INS_VELOCITY,
        v=_INS_VELOCITY,
        r=NavQuantity(noise=0.01 * DEG, latency=0.01),
    ),
    "low_cost": _preset(
        x=_USBL,
        y=_USBL,
        psi=NavQuantity(
            rate=100.0, latency=0.05, noise=0.5 * DEG, bias_sigma=1.0 * DEG, bias_tau=300.0
        ),
        u=_DVL,
        v=_DVL,
        r=NavQuantity(rate=100.0, latency=0.05, noise=0.3 * DEG, bias_sigma=0.1 * DEG),
    ),
}
NAV_PRESETS = tuple(PRESETS)
