"""The operations a control law computes with, for one run (floats, ``math``) or for a batch of
runs (arrays over the runs, numpy): a law written against :class:`Ops` serves both.

The idea is NumPy's array API (a function takes the namespace it computes with), cut down to
what a controller needs. Branches are :meth:`Ops.where` (both sides are evaluated); state is an
attribute that is a float in one run and an ``(n,)`` array in a batch (start it with
:meth:`Ops.zeros`). ``math`` and numpy agree to the last bit on ``+ - * /``, ``sqrt``, ``sin``,
``cos``, ``atan2`` and ``hypot`` here; ``tanh``, ``exp`` and the inverse hyperbolics can differ
in the last bit, which is why the batch engine's equivalence is stated to 1e-9 (docs/campaigns.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from auv_ftc_ros.core.saturation import saturate as _saturate_float


class Ops(Protocol):
    """The namespace a law computes with (:data:`SCALAR` or :func:`array_ops`): ``sqrt``,
    ``sin``, ``cos``, ``tanh``, ``exp``, ``atan2``, ``hypot``, ``abs``, ``minimum``, ``maximum``
    as in ``math`` / numpy, and:

    - ``where(condition, a, b)``: ``a`` where ``condition`` holds, else ``b`` (both evaluated);
    - ``saturate(x, bound)``: ``x`` limited to ``[-bound, bound]``, a non-finite ``x`` passed
      unchanged, so the engine's finiteness check still sees a diverged law (core/saturation.py);
    - ``zeros()``: ``0.0`` for one run, ``np.zeros(n)`` for a batch (a state's initial value).
    """

    batch: bool  # True for arrays over runs
    sqrt: Callable[[Any], Any]
    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    tanh: Callable[[Any], Any]
    exp: Callable[[Any], Any]
    atan2: Callable[[Any, Any], Any]
    hypot: Callable[[Any, Any], Any]
    abs: Callable[[Any], Any]
    minimum: Callable[[Any, Any], Any]
    maximum: Callable[[Any, Any], Any]
    where: Callable[[Any, Any, Any], Any]
    saturate: Callable[[Any, Any], Any]
    zeros: Callable[[], Any]


class ScalarOps:
    """:class:`Ops` of one run: ``math`` on floats."""

    batch = False
    sqrt, sin, cos, tanh, exp = math.sqrt, math.sin, math.cos, math.tanh, math.exp
    atan2, hypot, abs = math.atan2, math.hypot, abs
    minimum, maximum = min, max
    saturate = staticmethod(_saturate_float)

    @staticmethod
    def where(condition: Any, a: Any, b: Any) -> Any:
        """``a if condition else b``."""
        return a if condition else b

    @staticmethod
    def zeros() -> float:
        """``0.0``."""
        return 0.0


SCALAR = ScalarOps()


def saturate_array(x: Any, bound: Any) -> Any:
    """:func:`auv_ftc_ros.core.saturation.saturate` on arrays: finite values limited to
    ``[-bound, bound]``, non-finite ones passed on unchanged.
    """
    inside = (np.abs(x) <= bound) | ~np.isfinite(x)
    return np.where(inside, x, np.copysign(bound, x))


class ArrayOps:
    """:class:`Ops` of ``n`` runs: numpy on ``(n,)`` arrays."""

    batch = True
    sqrt, sin, cos, tanh, exp = np.sqrt, np.sin, np.cos, np.tanh, np.exp
    atan2, hypot, abs = np.arctan2, np.hypot, np.abs
    minimum, maximum, where = np.minimum, np.maximum, np.where
    saturate = staticmethod(saturate_array)

    def __init__(self, n: int) -> None:
        self.n = n

    def zeros(self) -> Any:
        """``np.zeros(n)``."""
        return np.zeros(self.n)


def array_ops(n: int) -> ArrayOps:
    """The namespace of a batch of ``n`` runs."""
    return ArrayOps(n)
