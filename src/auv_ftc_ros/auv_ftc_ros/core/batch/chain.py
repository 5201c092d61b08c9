"""The actuator chain of many runs: quantizer (15) with each run's own relay state, dead zone (11),
saturation and faults (10), on arrays over the runs. The laws are the single-run chain's
(:mod:`auv_ftc_ros.core.actuator_chain` and the modules it uses), called with
:data:`~auv_ftc_ros.core.ops.ARRAY`; what is here is the runs' state and the stacking of their
parameters.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from auv_ftc_ros.core.actuator_chain import ActuatorAxis, ActuatorChain
from auv_ftc_ros.core.batch.stacking import shared, stacked
from auv_ftc_ros.core.faults import FaultSpec, fault_law
from auv_ftc_ros.core.ops import ARRAY, RowPerRun
from auv_ftc_ros.core.quantizer import (
    HysteresisQuantizer,
    IdentityQuantizer,
    LogarithmicQuantizer,
    UniformQuantizer,
    relay_step,
    uniform_level,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


class BatchQuantizer:
    """One channel's quantizer for every run (all of one kind): the single-run quantizer's law
    (``relay_step``, ``uniform_level`` of :mod:`auv_ftc_ros.core.quantizer`) on arrays, with
    each run's own relay state.

    Args:
        quantizers: the runs' single-run quantizers (their parameters and tables are used).

    """

    def __init__(self, quantizers: Sequence[object]) -> None:
        self.kind = shared((type(q) for q in quantizers), "the kind of quantizer")
        self.n = len(quantizers)
        self.qs = list(quantizers)
        if self.kind is HysteresisQuantizer:
            hq = [q for q in quantizers if isinstance(q, HysteresisQuantizer)]
            self._tables = tuple(
                _one_or_per_run([getattr(q, name) for q in hq])
                for name in ("outputs", "up_thresholds", "down_thresholds")
            )
        elif self.kind is UniformQuantizer:
            self._step = np.array([q.step for q in quantizers if isinstance(q, UniformQuantizer)])
        elif self.kind not in (IdentityQuantizer, LogarithmicQuantizer):
            raise ValueError(f"no batch form of {self.kind.__name__}")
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
        out: FloatArray
        if self.kind is HysteresisQuantizer:
            k, sign, out = relay_step(ARRAY, self.k, self.sign, mu, *self._tables)
            self.k = np.where(active, k, self.k)
            self.sign = np.where(active, sign, self.sign)
        elif self.kind is LogarithmicQuantizer:
            out = self._log_levels(mu)
        else:
            out = uniform_level(ARRAY, mu, self._step)
        changed = active & (out != self.last)
        self.switches += changed
        self.last = np.where(active, out, self.last)
        return out

    def _log_levels(self, mu: FloatArray) -> FloatArray:
        """:meth:`LogarithmicQuantizer.level` of each run (``math.log`` per run: numpy's log
        differs in the last bit once in 10^4, enough to move a level at a threshold).
        """
        out = np.zeros(self.n)
        for i in np.flatnonzero(mu):
            q = self.qs[i]
            assert isinstance(q, LogarithmicQuantizer)
            out[i] = q.level(float(mu[i]))
        return out


def _one_or_per_run(tables: list[list[float]]) -> Any:
    """One table for every run when the runs' tables are equal (a sorted search moves every
    relay at once), else a row per run.
    """
    rows = np.array(tables)
    return rows[0] if bool((rows == rows[0]).all()) else RowPerRun(rows)


class BatchFaultState(NamedTuple):
    """The fault ground truth of one channel for every run."""

    gamma: FloatArray
    chi: FloatArray
    locked: BoolArray


class BatchFault:
    """One channel's fault for every run: :func:`auv_ftc_ros.core.faults.fault_law` on a
    :class:`FaultSpec` whose fields hold the runs' values (profiles and flags included).
    """

    def __init__(self, specs: Sequence[FaultSpec]) -> None:
        self.spec = stacked(specs, flags_per_run=True)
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
        tau, gamma, chi, locked, self.held, self.has_held = fault_law(
            ARRAY, self.spec, t, tau_f, self.held, self.has_held, active
        )
        return tau, BatchFaultState(gamma, chi, locked)


class BatchChainOutput(NamedTuple):
    """Every signal of the chains at one sample (pairs of arrays over the runs)."""

    q: tuple[FloatArray, FloatArray]
    dead_zone: tuple[FloatArray, FloatArray]
    tau: tuple[FloatArray, FloatArray]
    faults: tuple[BatchFaultState, BatchFaultState]


class BatchChain:
    """Both axes of every run's actuator chain."""

    def __init__(self, chains: Sequence[ActuatorChain]) -> None:
        self.n = len(chains)
        self.axes = []
        for i in range(2):
            chans: list[ActuatorAxis] = [c.axes[i] for c in chains]
            self.axes.append(
                (
                    BatchQuantizer([ch.quantizer for ch in chans]),
                    stacked([ch.dead_zone for ch in chans]),
                    np.array([ch.tau_max for ch in chans]),
                    BatchFault([ch.fault.spec for ch in chans]),
                )
            )

    def reset(self) -> None:
        """Every relay and lock back to the start."""
        for q, _, _, f in self.axes:
            q.reset()
            f.reset()

    @property
    def switches(self) -> IntArray:
        """Quantizer output switches per channel and run, shape ``(2, runs)``."""
        return np.array([q.switches for q, _, _, _ in self.axes])

    def apply(
        self, t: float, mu: tuple[FloatArray, FloatArray], active: BoolArray
    ) -> BatchChainOutput:
        """One sample for every run (only ``active`` runs update their states)."""
        qs, dzs, taus, states = [], [], [], []
        for (quant, dead_zone, tau_max, fault), m in zip(self.axes, mu, strict=True):
            j = quant.quantize(m, active)
            tau_f = ARRAY.saturate(dead_zone(j, ARRAY), tau_max)
            tau, st = fault.apply(t, tau_f, active)
            qs.append(j)
            dzs.append(tau_f)
            taus.append(tau)
            states.append(st)
        return BatchChainOutput(
            (qs[0], qs[1]), (dzs[0], dzs[1]), (taus[0], taus[1]), (states[0], states[1])
        )
