"""One single-run object standing for a batch of runs: a dataclass instance whose numeric fields
hold ``(n,)`` arrays of the runs' values, so the single-run code computes on arrays
(:mod:`auv_ftc_ros.core.ops`) and no batch twin restates it.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def per_run(value: Any, n: int) -> FloatArray:
    """``value`` as an ``(n,)`` float array: a law's output that is a constant (``0.0``, or a
    gain) is one value for every run.
    """
    if isinstance(value, np.ndarray) and value.shape == (n,) and value.dtype == np.float64:
        return value
    out: FloatArray = np.broadcast_to(np.asarray(value, dtype=float), (n,))
    return out


def shared(values: Iterable[Any], what: str) -> Any:
    """The one value every run of a batch has (``what``: what it is, for the error).

    Raises:
        ValueError: the runs differ in it.

    """
    distinct = set(values)
    if len(distinct) != 1:
        raise ValueError(f"the runs of a batch share {what}")
    return distinct.pop()


def stacked(items: Sequence[Any], flags_per_run: bool = False) -> Any:
    """One dataclass instance of ``items``' class whose every numeric field holds an ``(n,)``
    array of their values (a pair: a pair of arrays); a string, a flag or a count (``int``) is
    structural and must be the same in every run, unless ``flags_per_run`` (then it is an array
    too: a law that reads it through :meth:`~auv_ftc_ros.core.ops.Ops.where`, as a fault's
    profile). The dataclass's own checks are not run again.

    Raises:
        ValueError: a structural field that differs between the runs.

    """
    out = copy.copy(items[0])
    for f in dataclasses.fields(out):
        first = getattr(items[0], f.name)
        if dataclasses.is_dataclass(first):  # a nested part (a link's burst model)
            value: Any = stacked([getattr(i, f.name) for i in items], flags_per_run)
        elif isinstance(first, tuple):
            value = tuple(
                np.array([getattr(i, f.name)[j] for i in items], dtype=float)
                for j in range(len(first))
            )
        elif isinstance(first, bool | str | int):
            values = [getattr(i, f.name) for i in items]
            what = f"{f.name} (it is structural)"
            value = np.array(values) if flags_per_run else shared(values, what)
        else:
            value = np.array([getattr(i, f.name) for i in items], dtype=float)
        object.__setattr__(out, f.name, value)
    return out
