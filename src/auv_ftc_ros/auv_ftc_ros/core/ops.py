"""The operations a control law computes with, for one run (floats, ``math``) or for a batch of
runs (arrays over the runs, numpy): a law written against :class:`Ops` serves both.

The idea is NumPy's array API (a function takes the namespace it computes with), cut down to
what a controller needs. Branches are :meth:`Ops.where` (both sides are evaluated); a branch
that only skips work is ``if ops.any(condition):`` (taken when any run needs it); state is an
attribute that is a float (an array of its shape) in one run and an array with a leading axis
over the runs in a batch (start it with :meth:`Ops.zeros`). A neural network's linear algebra
is :meth:`Ops.matvec`, :meth:`Ops.outer` and :meth:`Ops.norm`; a per-run constant that
multiplies such an array is :meth:`Ops.per_run`. ``math`` and numpy agree to the last bit on
``+ - * /``, ``sqrt``, ``sin``, ``cos``, ``atan2`` and ``hypot`` here; ``tanh``, ``exp`` and the
(inverse) hyperbolics can differ in the last bit, and a batch's sums of products (``matvec``,
``norm``) add in another order, which is why the batch engine's equivalence is stated to
1e-9 (docs/campaigns.md).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from auv_ftc_ros.core.saturation import saturate as _saturate_float


class Ops(Protocol):
    """The namespace a law computes with (:data:`SCALAR` or :func:`array_ops`): ``sqrt``,
    ``sin``, ``cos``, ``tanh``, ``exp``, ``sinh``, ``asinh``, ``atan2``, ``hypot``, ``abs``,
    ``minimum``, ``maximum`` as in ``math`` / numpy, and:

    - ``where(condition, a, b)``: ``a`` where ``condition`` holds, else ``b`` (both evaluated);
    - ``any(condition)``, ``all(condition)``: over the runs (one run: the condition itself);
    - ``saturate(x, bound)``: ``x`` limited to ``[-bound, bound]``, a non-finite ``x`` passed
      unchanged, so the engine's finiteness check still sees a diverged law (core/saturation.py);
    - ``zeros(*shape)``: a state's initial value: ``0.0`` (``np.zeros(shape)``) for one run,
      ``np.zeros((n, *shape))`` for a batch;
    - ``matvec(a, x)``, ``outer(left, right, out)``, ``norm(v)``: ``a @ x``, the outer product
      of a pair and a vector written into ``out``, the Euclidean norm of a vector, each per run
      in a batch;
    - ``per_run(x, dims)``: a per-run constant ready to multiply an array of ``dims`` more axes
      (one run: ``x`` itself);
    - ``floor``, ``ceil``, ``copysign``, ``logical_not``;
    - ``relay(k, a, up, down)``: a relay's move over increasing threshold tables (the quantizer
      of eq. (15)).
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

    def sinh(self, x: Any, /) -> Any:
        """Hyperbolic sine."""

    def asinh(self, x: Any, /) -> Any:
        """Inverse hyperbolic sine."""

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

    def any(self, condition: Any, /) -> bool:
        """Whether the condition holds in any run."""

    def all(self, condition: Any, /) -> bool:
        """Whether the condition holds in every run."""

    def saturate(self, x: Any, bound: Any, /) -> Any:
        """``x`` within ``[-bound, bound]``; a non-finite ``x`` unchanged."""

    def zeros(self, *shape: int) -> Any:
        """A state's initial value: ``0.0``, or zeros of ``shape`` (per run in a batch)."""

    def matvec(self, a: Any, x: Any, /) -> Any:
        """``a @ x`` (per run in a batch)."""

    def outer(self, left: Sequence[Any], right: Any, out: Any, /) -> None:
        """``out[i, j] = left[i] * right[j]`` (per run in a batch), written into ``out``."""

    def norm(self, v: Any, /) -> Any:
        """The Euclidean norm of the vector ``v`` (per run in a batch)."""

    def per_run(self, x: Any, dims: int, /) -> Any:
        """``x`` shaped to multiply an array with ``dims`` axes beyond the runs' axis."""

    def floor(self, x: Any, /) -> Any:
        """The largest integer not above ``x``."""

    def ceil(self, x: Any, /) -> Any:
        """The smallest integer not below ``x``."""

    def logical_not(self, x: Any, /) -> Any:
        """``not x`` (of a flag, or of each run's flag)."""

    def copysign(self, x: Any, y: Any, /) -> Any:
        """``|x|`` with the sign of ``y``."""

    def relay(self, k: Any, a: Any, up: Any, down: Any, /) -> Any:
        """The state a relay reaches from ``k`` for the input ``a``: up while ``a > up[k]``, then
        down while ``a <= down[k]``; both tables increase with the state, ``up[-1]`` is ``inf`` and
        ``down[0]`` is ``-inf`` (a batch: one pair of tables for every run, or a row per run).
        """


class ScalarOps:
    """:class:`Ops` of one run: ``math`` on floats."""

    batch = False
    sqrt, sin, cos = staticmethod(math.sqrt), staticmethod(math.sin), staticmethod(math.cos)
    tanh, exp = staticmethod(math.tanh), staticmethod(math.exp)
    sinh, asinh = staticmethod(math.sinh), staticmethod(math.asinh)
    atan2, hypot, abs = staticmethod(math.atan2), staticmethod(math.hypot), staticmethod(abs)
    minimum, maximum = staticmethod(min), staticmethod(max)
    any = all = staticmethod(bool)
    saturate = staticmethod(_saturate_float)

    @staticmethod
    def where(condition: Any, a: Any, b: Any) -> Any:
        """``a if condition else b``."""
        return a if condition else b

    @staticmethod
    def zeros(*shape: int) -> Any:
        """``0.0``, or ``np.zeros(shape)``."""
        return np.zeros(shape) if shape else 0.0

    @staticmethod
    def matvec(a: Any, x: Any) -> Any:
        """``a @ x``."""
        return a @ x

    @staticmethod
    def outer(left: Sequence[Any], right: Any, out: Any) -> None:
        """``np.multiply.outer(left, right)`` into ``out``."""
        np.multiply.outer(left, right, out=out)

    @staticmethod
    def norm(v: Any) -> float:
        """``sqrt(v @ v)``."""
        return math.sqrt(v @ v)

    @staticmethod
    def per_run(x: Any, dims: int) -> Any:
        """``x``."""
        return x

    floor, ceil = staticmethod(math.floor), staticmethod(math.ceil)
    copysign, logical_not = staticmethod(math.copysign), staticmethod(operator.not_)

    @staticmethod
    def relay(k: Any, a: Any, up: Any, down: Any) -> Any:
        """The relay's moves one threshold at a time (usually none or one: cheaper than a search
        on a list of floats).
        """
        while a > up[k]:
            k += 1
        while a <= down[k]:
            k -= 1
        return k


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
    sinh, asinh = staticmethod(np.sinh), staticmethod(np.arcsinh)
    atan2, hypot, abs = staticmethod(np.arctan2), staticmethod(np.hypot), staticmethod(np.abs)
    minimum, maximum = staticmethod(np.minimum), staticmethod(np.maximum)
    where = staticmethod(np.where)
    saturate = staticmethod(saturate_array)

    def __init__(self, n: int) -> None:
        self.n = n

    @staticmethod
    def any(condition: Any) -> bool:
        """``np.any``."""
        return bool(np.any(condition))

    @staticmethod
    def all(condition: Any) -> bool:
        """``np.all``."""
        return bool(np.all(condition))

    def zeros(self, *shape: int) -> Any:
        """``np.zeros((n, *shape))``."""
        return np.zeros((self.n, *shape))

    @staticmethod
    def matvec(a: Any, x: Any) -> Any:
        """``a[k] @ x[k]`` for every run ``k``."""
        return np.einsum("nij,nj->ni", a, x)

    @staticmethod
    def outer(left: Sequence[Any], right: Any, out: Any) -> None:
        """The outer product of ``left``'s values and ``right`` for every run ``k``."""
        np.multiply(np.stack(left, axis=1)[:, :, None], right[:, None, :], out=out)

    @staticmethod
    def norm(v: Any) -> Any:
        """``sqrt(sum(v[k] * v[k]))`` for every run ``k``."""
        return np.sqrt(np.sum(v * v, axis=1))

    @staticmethod
    def per_run(x: Any, dims: int) -> Any:
        """``x`` with ``dims`` axes of length 1 appended."""
        return np.reshape(x, np.shape(x) + (1,) * dims)

    floor, ceil = staticmethod(np.floor), staticmethod(np.ceil)
    copysign, logical_not = staticmethod(np.copysign), staticmethod(np.logical_not)

    @staticmethod
    def relay(k: Any, a: Any, up: Any, down: Any) -> Any:
        """The relay's moves in closed form: "up while ``a > up[k]``" ends at the first ``j >= k``
        with ``up[j] >= a`` and "down while ``a <= down[k]``" at the last ``j`` at or below that
        with ``down[j] < a`` (increasing tables), i.e. a sorted search of each table.
        """
        if isinstance(up, RowPerRun):  # count the thresholds below a: the search, per row
            up_to = np.sum(up.rows < a[:, None], axis=1)
            down_to = np.sum(down.rows < a[:, None], axis=1) - 1
        else:  # the usual case: one table for every run
            up_to = np.searchsorted(up, a, side="left")
            down_to = np.searchsorted(down, a, side="left") - 1
        return np.minimum(np.maximum(k, up_to), down_to)


class RowPerRun:
    """A table with a row per run of a batch, indexed by a state per run: ``table[k]`` is
    ``rows[i, k[i]]`` for every run ``i`` (a table every run shares is a 1-D array, indexed the
    same way), so a law's ``table[k]`` serves one run, a shared table and this alike.
    """

    def __init__(self, rows: Any) -> None:
        self.rows = rows

    def __getitem__(self, k: Any) -> Any:
        """``rows[i, k[i]]`` for every run ``i``."""
        return np.take_along_axis(self.rows, np.asarray(k)[:, None], axis=1)[:, 0]


ARRAY = ArrayOps(0)  # for a function of arrays that starts no state (no zeros())


def array_ops(n: int) -> ArrayOps:
    """The namespace of a batch of ``n`` runs."""
    return ArrayOps(n)
