"""The actuator chain of many runs: quantizer (15) with each run's own relay state, dead zone (11),
saturation and faults (10), on arrays over the runs (the single-run twin is
:mod:`auv_ftc_ros.core.actuator_chain`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from auv_ftc_ros.core.actuator_chain import ActuatorChain, ActuatorChannel
from auv_ftc_ros.core.faults import FaultSpec
from auv_ftc_ros.core.ops import saturate_array as saturate
from auv_ftc_ros.core.quantizer import (
    HysteresisQuantizer,
    IdentityQuantizer,
    LogarithmicQuantizer,
    UniformQuantizer,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


class BatchQuantizer:
    """One channel's quantizer for every run (all of one kind).

    Args:
        quantizers: the runs' single-run quantizers (their parameters and thresholds are used).

    """

    def __init__(self, quantizers: Sequence[object]) -> None:
        kinds = {type(q) for q in quantizers}
        if len(kinds) != 1:
            raise ValueError("the runs of a batch share the kind of quantizer")
        self.kind = kinds.pop()
        self.n = len(quantizers)
        self.qs = list(quantizers)
        if self.kind is HysteresisQuantizer:
            hq = [q for q in quantizers if isinstance(q, HysteresisQuantizer)]
            self._out = np.array([q._out for q in hq])  # (runs, states)
            self._up = np.array([q._up for q in hq])
            self._down = np.array([q._down for q in hq])
            # the usual case: one table for every run, so a sorted search moves every relay
            self._shared = bool(
                (self._up == self._up[0]).all() and (self._down == self._down[0]).all()
            )
        elif self.kind is LogarithmicQuantizer:
            lq = [q for q in quantizers if isinstance(q, LogarithmicQuantizer)]
            self._umin = np.array([q.u_min for q in lq])
            self._delta = np.array([q.delta for q in lq])
            self._rho = np.array([q.rho for q in lq])
            self._levels = np.array([q.levels for q in lq])
        elif self.kind is UniformQuantizer:
            self._step = np.array([q.step for q in quantizers if isinstance(q, UniformQuantizer)])
        elif self.kind is not IdentityQuantizer:
            raise ValueError(f"no batch form of {self.kind.__name__}")
        self._rows = np.arange(self.n)
        self.reset()

    def reset(self) -> None:
        """Outputs 0, no switches."""
        self.k = np.zeros(self.n, dtype=np.int64)
        self.sign = np.zeros(self.n)
        self.last = np.zeros(self.n)
        self.switches = np.zeros(self.n, dtype=np.int64)

    def quantize(self, mu: FloatArray, active: BoolArray) -> FloatArray:
        """``Q(mu)`` of every run; only ``active`` runs update their state and switch counts."""
        if self.kind is IdentityQuantizer:
            return mu.copy()
        if self.kind is HysteresisQuantizer:
            out = self._relay(mu, active)
        elif self.kind is LogarithmicQuantizer:
            out = self._log_levels(mu)
        else:
            out = np.copysign(self._step * np.floor(np.abs(mu) / self._step + 0.5), mu)
        changed = active & (out != self.last)
        self.switches += changed
        self.last = np.where(active, out, self.last)
        return out

    def _relay(self, mu: FloatArray, active: BoolArray) -> FloatArray:
        """:meth:`HysteresisQuantizer.quantize` for every run (same thresholds, same moves)."""
        a = np.abs(mu)
        sign = np.where(mu > 0.0, 1.0, np.where(mu < 0.0, -1.0, self.sign))
        k = np.where((sign != self.sign) & (self.k != 0), 0, self.k)
        rows = self._rows
        if self._shared:
            # the relay's loops in closed form: both threshold tables increase with the state,
            # so "up while |mu| > up[k]" ends at the first j >= k with up[j] >= |mu|, and "down
            # while |mu| <= down[k]" at the last j <= k with down[j] < |mu|
            up_to = np.searchsorted(self._up[0], a, side="left")
            k = np.minimum(np.maximum(k, up_to), np.searchsorted(self._down[0], a, side="left") - 1)
        else:
            while True:  # up[top] is inf
                up = a > self._up[rows, k]
                if not up.any():
                    break
                k = k + up
            while True:  # down[0] is -inf
                down = a <= self._down[rows, k]
                if not down.any():
                    break
                k = k - down
        self.k = np.where(active, k, self.k)
        self.sign = np.where(active, sign, self.sign)
        out: FloatArray = self._out[rows, k] * sign
        return out

    def _log_levels(self, mu: FloatArray) -> FloatArray:
        """:meth:`LogarithmicQuantizer.level` for every run (``math.log`` per run: numpy's log
        differs in the last bit once in 10^4, enough to move a level at a threshold).
        """
        out = np.zeros(self.n)
        a = np.abs(mu)
        above = a > self._umin / (1.0 + self._delta)
        for i in np.nonzero(above)[0]:
            q = self.qs[i]
            assert isinstance(q, LogarithmicQuantizer)
            out[i] = q.level(float(mu[i]))
        return out


class BatchFaultState(NamedTuple):
    """The fault ground truth of one channel for every run."""

    gamma: FloatArray
    chi: FloatArray
    locked: BoolArray


class BatchFault:
    """:class:`auv_ftc_ros.core.faults.ChannelFault` for every run (eq. (10), lock-in-place)."""

    def __init__(self, specs: Sequence[FaultSpec]) -> None:
        def col(name: str) -> NDArray[Any]:
            return np.array([getattr(s, name) for s in specs])

        self.enabled, self.lock, self.lock_hold = col("enabled"), col("lock"), col("lock_hold")
        self.loe, self.bias, self.lock_value = col("loe"), col("bias"), col("lock_value")
        self.start, self.ramp, self.period, self.duty = (col("start"), col("ramp_duration"),
                                                         col("period"), col("duty"))  # fmt: skip
        prof = col("profile")
        self.is_ramp, self.is_int = prof == "ramp", prof == "intermittent"
        self.n = len(specs)
        self.reset()

    def reset(self) -> None:
        """Release every lock."""
        self.held = np.zeros(self.n)
        self.has_held = np.zeros(self.n, dtype=bool)

    def apply(
        self, t: float, tau_f: FloatArray, active: BoolArray
    ) -> tuple[FloatArray, BatchFaultState]:
        """``tau = gamma (locked or live tau_f) + chi`` for every run."""
        on = self.enabled & (t >= self.start)
        since = t - self.start
        a = np.where(self.is_ramp, np.minimum(1.0, since / self.ramp), 1.0)
        pulse = np.remainder(since, self.period) < self.duty * self.period
        a = np.where(self.is_int, np.where(pulse, 1.0, 0.0), a)
        a = np.where(on, a, 0.0)
        gamma = 1.0 - a * (1.0 - self.loe)
        chi = a * self.bias
        locked = on & self.lock & (a >= 1.0)
        capture = locked & ~self.has_held & active
        value = np.where(self.lock_hold, tau_f, self.lock_value)
        self.held = np.where(capture, value, self.held)
        self.has_held = np.where(active, locked, self.has_held)
        live = np.where(locked, self.held, tau_f)
        tau = np.where(on, gamma * live + chi, tau_f)
        return tau, BatchFaultState(np.where(on, gamma, 1.0), np.where(on, chi, 0.0), locked)


class BatchChainOutput(NamedTuple):
    """Every signal of the chains at one sample (pairs of arrays over the runs)."""

    q: tuple[FloatArray, FloatArray]
    dead_zone: tuple[FloatArray, FloatArray]
    tau: tuple[FloatArray, FloatArray]
    faults: tuple[BatchFaultState, BatchFaultState]


class BatchChain:
    """Both channels of every run's actuator chain."""

    def __init__(self, chains: Sequence[ActuatorChain]) -> None:
        self.n = len(chains)
        self.channels = []
        for i in range(2):
            chans: list[ActuatorChannel] = [c.channels[i] for c in chains]
            dz = [ch.dead_zone for ch in chans]
            self.channels.append((
                BatchQuantizer([ch.quantizer for ch in chans]),
                tuple(np.array([getattr(d, k) for d in dz])
                      for k in ("a_right", "a_left", "b_right", "b_left")),
                np.array([ch.tau_max for ch in chans]),
                BatchFault([ch.fault.spec for ch in chans]),
            ))  # fmt: skip

    def reset(self) -> None:
        """Every relay and lock back to the start."""
        for q, _, _, f in self.channels:
            q.reset()
            f.reset()

    @property
    def switches(self) -> IntArray:
        """Quantizer output switches per channel and run, shape ``(2, runs)``."""
        return np.array([q.switches for q, _, _, _ in self.channels])

    def apply(
        self, t: float, mu: tuple[FloatArray, FloatArray], active: BoolArray
    ) -> BatchChainOutput:
        """One sample for every run (only ``active`` runs update their states)."""
        qs, dzs, taus, states = [], [], [], []
        for (quant, (a_r, a_l, b_r, b_l), tau_max, fault), m in zip(self.channels, mu, strict=True):
            j = quant.quantize(m, active)
            dz = np.where(j >= b_r, a_r * (j - b_r), np.where(j <= b_l, a_l * (j - b_l), 0.0))
            tau_f = saturate(dz, tau_max)
            tau, st = fault.apply(t, tau_f, active)
            qs.append(j)
            dzs.append(tau_f)
            taus.append(tau)
            states.append(st)
        return BatchChainOutput((qs[0], qs[1]), (dzs[0], dzs[1]), (taus[0], taus[1]),
                                (states[0], states[1]))  # fmt: skip
