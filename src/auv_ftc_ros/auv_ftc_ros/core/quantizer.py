"""Input quantizers on the controller-to-actuator link: the hysteresis quantizer of eq. (15)
and static logarithmic, uniform and identity quantizers for comparison.

Each quantizer is per channel and holds at most a scalar state; call :meth:`quantize` exactly
once per control sample (never inside integrator stages). All of them are odd: they work on
``|mu|`` and apply ``sign(mu)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

from auv_ftc_ros.core.ops import SCALAR, Ops
from auv_msgs_py.params import param


class Quantizer(Protocol):
    """One channel of an input quantizer."""

    switches: int  # output changes since the last reset (the link's traffic, figure 8)

    def reset(self) -> None:
        """Forget the held output."""

    def quantize(self, mu: float) -> float:
        """Return ``Q(mu)`` and update the internal state."""


def _check_log_params(u_min: float, delta: float, levels: int) -> None:
    if not (math.isfinite(u_min) and u_min > 0.0):
        raise ValueError(f"quantizer.u_min must be finite and > 0, got {u_min!r}")
    if not (0.0 < delta < 1.0):
        raise ValueError(f"quantizer.delta must lie in (0, 1), got {delta!r}")
    if levels < 1:
        raise ValueError(f"quantizer.levels must be >= 1, got {levels!r}")


@dataclass
class HysteresisQuantizer:
    """Hysteresis-logarithmic quantizer, eq. (15) (Zhou, Wen and Yang, IEEE TAC 2014).

    Levels ``u_i = rho^(1-i) u_min`` (i = 1..levels), ``rho = (1-delta)/(1+delta)``; output set
    ``{0, +-u_i, +-u_i (1+delta)}``. Implemented as a relay (errata): the state is the last
    output magnitude and it moves only when ``|mu|`` crosses a switching threshold of (15):

    - from 0, up to ``u_1`` when ``|mu| > u_min``;
    - from ``u_i``, up to ``u_i (1+delta)`` when ``|mu| > u_i / (1-delta)``; down to ``u_(i-1)
      (1+delta)`` (or 0 for i = 1) when ``|mu| <= u_i / (1+delta)``;
    - from ``u_i (1+delta)``, up to ``u_(i+1)`` when ``|mu| > u_(i+1)``; down to ``u_i`` when
      ``|mu| <= u_i``.

    Multiple thresholds crossed in one sample are followed in one call, so a jump of the input
    lands on the level (15) assigns to it. Above the top level the output saturates at
    ``u_levels (1+delta)``. The case "rising with ``|mu| <= u_min/(1+delta)``" that (15) leaves
    undefined outputs 0. A sign change of ``mu`` restarts the relay from 0 (odd symmetry).
    """

    u_min: float = param(5.0, "smallest level u_min per channel (N, N m)")
    delta: float = param(0.2, "delta in (0, 1) per channel, rho = (1-d)/(1+d)")
    levels: int = param(50, "number of levels i", lo=1, hi=1000)
    # state: 0 = output 0; 2i-1 = output u_i; 2i = output u_i (1+delta), i = 1..levels
    _k: int = field(default=0, init=False)
    _sign: float = field(default=0.0, init=False)
    switches: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        _check_log_params(self.u_min, self.delta, self.levels)
        self.rho = (1.0 - self.delta) / (1.0 + self.delta)
        self._u = [self.u_min * self.rho ** (1 - i) for i in range(1, self.levels + 1)]
        # per state k: output, |mu| above which it moves up, |mu| at or below which it moves down
        top = 2 * self.levels
        self.outputs = [self._output(k) for k in range(top + 1)]
        self.up_thresholds = [self._up_threshold(k) for k in range(top)] + [math.inf]
        self.down_thresholds = [-math.inf] + [self._down_threshold(k) for k in range(1, top + 1)]

    def reset(self) -> None:
        """Output 0, no switches counted."""
        self._k = 0
        self._sign = 0.0
        self.switches = 0

    def level(self, i: int) -> float:
        """``u_i`` for ``i = 1..levels``."""
        return self._u[i - 1]

    def _output(self, k: int) -> float:
        if k == 0:
            return 0.0
        i = (k + 1) // 2
        return self._u[i - 1] * (1.0 + self.delta) if k % 2 == 0 else self._u[i - 1]

    def _up_threshold(self, k: int) -> float:
        """|mu| must exceed this to move up from state k."""
        if k == 0:
            return self.u_min
        i = (k + 1) // 2
        if k % 2 == 1:
            return self._u[i - 1] / (1.0 - self.delta)
        return self._u[i] if i < self.levels else math.inf

    def _down_threshold(self, k: int) -> float:
        """Moving down from state k when |mu| <= this."""
        i = (k + 1) // 2
        if k % 2 == 1:
            return self._u[i - 1] / (1.0 + self.delta)
        return self._u[i - 1]

    def quantize(self, mu: float) -> float:
        """Relay step of eq. (15); returns ``Q(mu)``."""
        if not math.isfinite(mu):
            raise ValueError(f"non-finite quantizer input {mu!r}")
        out_old = self.outputs[self._k] * self._sign
        out: float
        self._k, self._sign, out = relay_step(
            SCALAR, self._k, self._sign, mu, self.outputs, self.up_thresholds, self.down_thresholds
        )
        if out != out_old:
            self.switches += 1
        return out


def relay_step(
    ops: Ops, k: Any, sign: Any, mu: Any, outputs: Any, up: Any, down: Any
) -> tuple[Any, Any, Any]:
    """One sample of the relay of eq. (15) (:class:`HysteresisQuantizer`), for one run (floats)
    or a batch (arrays, the tables shared or a row per run).

    Args:
        ops: what it computes with.
        k: the relay's state (see :class:`HysteresisQuantizer`).
        sign: the sign of the last output (0.0 before the first nonzero input).
        mu: the input.
        outputs: per state, the output magnitude (indexed ``outputs[k]``: a list, an array, or
            a table of a row per run that takes an index per run).
        up: per state, the ``|mu|`` above which it moves up (``inf`` at the top).
        down: per state, the ``|mu|`` at or below which it moves down (``-inf`` at 0).

    Returns:
        ``(k, sign, Q(mu))``: the new state and the output.

    """
    new_sign = ops.where(mu > 0.0, 1.0, ops.where(mu < 0.0, -1.0, sign))
    # the output must follow the sign: restart from 0 on the other side
    k = ops.relay(ops.where((new_sign != sign) & (k != 0), 0, k), ops.abs(mu), up, down)
    return k, new_sign, outputs[k] * new_sign


class _StaticQuantizer:
    """A memoryless map ``Q(mu)`` (:meth:`level`), with the finite-input check and the count of
    output switches every quantizer keeps.
    """

    switches: int
    _last: float

    def reset(self) -> None:
        """No state but the switch counter."""
        self.switches = 0
        self._last = 0.0

    def level(self, mu: float) -> float:
        """The static map (a finite ``mu``)."""
        raise NotImplementedError

    def quantize(self, mu: float) -> float:
        """``Q(mu)``, counting a switch when it differs from the previous output."""
        if not math.isfinite(mu):
            raise ValueError(f"non-finite quantizer input {mu!r}")
        out = self.level(mu)
        if out != self._last:
            self.switches += 1
        self._last = out
        return out


@dataclass
class LogarithmicQuantizer(_StaticQuantizer):
    """Static logarithmic quantizer (Fu and Xie 2005): ``Q = u_i sign(mu)`` when
    ``u_i/(1+delta) < |mu| <= u_i/(1-delta)``, 0 below ``u_min/(1+delta)``. Same levels as the
    hysteresis quantizer, no memory, so it chatters when ``mu`` sits on a threshold.
    """

    u_min: float = 5.0
    delta: float = 0.2
    levels: int = 50
    switches: int = field(default=0, init=False)
    _last: float = field(default=0.0, init=False)

    def __post_init__(self) -> None:
        _check_log_params(self.u_min, self.delta, self.levels)
        self.rho = (1.0 - self.delta) / (1.0 + self.delta)

    def level(self, mu: float) -> float:
        """The level of ``|mu|``, with the sign of ``mu``."""
        a = abs(mu)
        if a <= self.u_min / (1.0 + self.delta):
            return 0.0
        # smallest i with |mu| <= u_i/(1-delta), u_i = u_min rho^(1-i)
        x = math.log(a * (1.0 - self.delta) / self.u_min) / math.log(1.0 / self.rho)
        i = min(max(1, math.ceil(x - 1e-12) + 1), self.levels)
        return math.copysign(self.u_min * self.rho ** (1 - i), mu)


@dataclass
class UniformQuantizer(_StaticQuantizer):
    """Uniform (mid-tread) quantizer with step ``step``: ``Q = step round(mu / step)``."""

    step: float = param(5.0, "uniform quantizer step per channel")
    switches: int = field(default=0, init=False)
    _last: float = field(default=0.0, init=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.step) and self.step > 0.0):
            raise ValueError(f"quantizer.step must be finite and > 0, got {self.step!r}")

    def level(self, mu: float) -> float:
        """``step * round(mu / step)``, ties away from zero (odd symmetry)."""
        level: float = uniform_level(SCALAR, mu, self.step)
        return level


def uniform_level(ops: Ops, mu: Any, step: Any) -> Any:
    """:meth:`UniformQuantizer.level` of one run or of a batch (``step`` per run)."""
    return ops.copysign(step * ops.floor(ops.abs(mu) / step + 0.5), mu)


@dataclass
class IdentityQuantizer:
    """No quantization (``Q(mu) = mu``)."""

    switches: int = field(default=0, init=False)

    def reset(self) -> None:
        """Nothing to reset."""
        self.switches = 0

    def quantize(self, mu: float) -> float:
        """Pass through (finite values only)."""
        if not math.isfinite(mu):
            raise ValueError(f"non-finite quantizer input {mu!r}")
        return float(mu)


QUANTIZER_TYPES = ("hysteresis", "logarithmic", "uniform", "none")


def make_quantizer(
    kind: str, u_min: float = 5.0, delta: float = 0.2, levels: int = 50, step: float = 5.0
) -> Quantizer:
    """Build one channel's quantizer by name (see :data:`QUANTIZER_TYPES`)."""
    if kind == "hysteresis":
        return HysteresisQuantizer(u_min=u_min, delta=delta, levels=levels)
    if kind == "logarithmic":
        return LogarithmicQuantizer(u_min=u_min, delta=delta, levels=levels)
    if kind == "uniform":
        return UniformQuantizer(step=step)
    if kind == "none":
        return IdentityQuantizer()
    raise ValueError(f"unknown quantizer type {kind!r}; expected one of {QUANTIZER_TYPES}")
