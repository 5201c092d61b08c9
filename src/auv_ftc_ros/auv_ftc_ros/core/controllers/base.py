"""What every controller provides, and the measurements it gets."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple, Protocol, Self

import numpy as np
from numpy.typing import NDArray

from auv_ftc_ros.core.ops import Ops
from auv_ftc_ros.core.trajectories import RefSample

FloatArray = NDArray[np.float64]


class ControlOutput(NamedTuple):
    """The command ``mu = (mu_u, mu_r)`` (N, N m) and named pairs of internals for diagnostics.

    A NamedTuple of floats rather than arrays: it is built at every control sample.
    """

    mu: tuple[float, float]
    internals: dict[str, tuple[float, float]]


class Controller(Protocol):
    """A discrete-time controller sampled every ``control_period`` seconds.

    ``compute`` returns the command for the current sample from the current estimates, then
    advances its internal (adaptive) states to the next sample. It is called once per sample.
    """

    name: str

    def reset(self) -> None:
        """Back to the initial estimates."""

    def compute(self, t: float, state: Sequence[float], ref: RefSample) -> ControlOutput:
        """Command for state ``[x, y, psi, u, v, r]`` and reference sample ``ref`` at ``t``."""

    def retune(self, other: Self) -> None:
        """Adopt the gains and options of ``other`` (the same controller type built from changed
        parameters) mid-run, keeping the adaptive estimates.

        Raises:
            ValueError: for a change the estimates cannot follow (the number of RBF nodes).

        """


class State(NamedTuple):
    """The measured state: floats for one run, ``(n,)`` arrays for a batch."""

    x: Any
    y: Any
    psi: Any
    u: Any
    v: Any
    r: Any


Pair = tuple[Any, Any]  # one value per channel: floats in one run, arrays in a batch


def channel_pair(value: Any, name: str, ops: Ops) -> Pair:
    """A gain per channel from a scalar or a pair: Python floats in one run (checked by
    :func:`vector2`), the stacked arrays as they are in a batch.
    """
    if ops.batch:
        return (value[0], value[1]) if isinstance(value, tuple) else (value, value)
    a, b = vector2(value, name).tolist()
    return (a, b)


def vector2(value: object, name: str) -> FloatArray:
    """A length-2 float array from a scalar or a pair (diagonal gains are given as pairs)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(2, float(arr))
    if arr.shape != (2,):
        raise ValueError(f"{name} must be a scalar or a pair, got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return arr
