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

    @property
    def batch(self) -> bool:
        """True for arrays over runs."""

    def sqrt(self, x: Any, /) -> Any:
        """Square root."""

    def sin(self, x: Any, /) -> Any:
        """Sine."""

    def cos(self, x: Any, /) -> Any:
        """Cosine."""

    def tanh(self, x: Any, /) -> Any:
        """Hyperbolic tangent."""

    def exp(self, x: Any, /) -> Any:
        """Exponential."""

    def atan2(self, y: Any, x: Any, /) -> Any:
        """Angle of the point ``(x, y)``."""

    def hypot(self, x: Any, y: Any, /) -> Any:
        """``sqrt(x^2 + y^2)``."""

    def abs(self, x: Any, /) -> Any:
        """Absolute value."""

    def minimum(self, a: Any, b: Any, /) -> Any:
        """The smaller of two."""

    def maximum(self, a: Any, b: Any, /) -> Any:
        """The larger of two."""

    def where(self, condition: Any, a: Any, b: Any, /) -> Any:
        """``a`` where ``condition`` holds, else ``b``."""

    def saturate(self, x: Any, bound: Any, /) -> Any:
        """``x`` within ``[-bound, bound]``; a non-finite ``x`` unchanged."""

    def zeros(self) -> Any:
        """A state's initial value: ``0.0`` or ``np.zeros(n)``."""


class ScalarOps:
    """:class:`Ops` of one run: ``math`` on floats."""

    batch = False
    sqrt, sin, cos = staticmethod(math.sqrt), staticmethod(math.sin), staticmethod(math.cos)
    tanh, exp = staticmethod(math.tanh), staticmethod(math.exp)
    atan2, hypot, abs = staticmethod(math.atan2), staticmethod(math.hypot), staticmethod(abs)
    minimum, maximum = staticmethod(min), staticmethod(max)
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
    sqrt, sin, cos = staticmethod(np.sqrt), staticmethod(np.sin), staticmethod(np.cos)
    tanh, exp = staticmethod(np.tanh), staticmethod(np.exp)
    atan2, hypot, abs = staticmethod(np.arctan2), staticmethod(np.hypot), staticmethod(np.abs)
    minimum, maximum = staticmethod(np.minimum), staticmethod(np.maximum)
    where = staticmethod(np.where)
    saturate = staticmethod(saturate_array)

    def __init__(self, n: int) -> None:
        self.n = n

    def zeros(self) -> Any:
        """``np.zeros(n)``."""
        return np.zeros(self.n)


ARRAY = ArrayOps(0)  # for a function of arrays that starts no state (no zeros())


def array_ops(n: int) -> ArrayOps:
    """The namespace of a batch of ``n`` runs."""
    return ArrayOps(n)
