"""Counting numpy calls: what ``auv-ftc bench campaign --breakdown`` prints per control period.

``sys.setprofile`` does not see them: a ufunc (``np.cos``, and every operator, ``a * b``) is not
a C function to the profiler, and array methods and indexing are no calls at all. So a counted
run does two things, neither of which changes a bit of the arithmetic:

- :func:`counting_numpy` stands a counting wrapper in for every function and ufunc of the
  ``numpy`` namespace (``np.where``, ``np.full``, ``np.cos`` ...), looked up there at each call;
- :func:`count_arrays` turns the arrays an object holds into :class:`CountedArray` views of the
  same memory, which count every ufunc applied to them (operators included), every numpy
  function given them, and every indexing; what is computed from them is counted in turn.

A call made inside a counted call (``np.clip`` calls ufuncs) is not counted again. Not counted:
array methods other than indexing (``copy``, ``reshape``, ``sum`` counts as its ufunc's
``reduce``), and calls on arrays that never met a counted one through names bound before the
counting began (``from numpy import cos``: none in this project's batch code).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import numpy as np


class Counter:
    """The numpy calls made since the counting began (:attr:`calls`)."""

    def __init__(self) -> None:
        self.calls = 0
        self.depth = 0  # > 0: inside a counted call, whose own calls are not counted

    def enter(self) -> None:
        """One call begins (counted when it is not inside another)."""
        if self.depth == 0:
            self.calls += 1
        self.depth += 1

    def leave(self) -> None:
        """The call ends."""
        self.depth -= 1


COUNTER = Counter()  # the one every counted array and wrapper reports to


def _plain(x: Any) -> Any:
    if isinstance(x, CountedArray):
        return x.view(np.ndarray)
    if isinstance(x, tuple):
        return tuple(_plain(i) for i in x)
    if isinstance(x, list):
        return [_plain(i) for i in x]
    return x


def _counted(x: Any) -> Any:
    if type(x) is np.ndarray:
        return x.view(CountedArray)
    if isinstance(x, tuple):
        return tuple(_counted(i) for i in x)
    return x


class CountedArray(np.ndarray):
    """An array whose ufuncs, numpy functions and indexing count as calls (see the module
    docstring); the numbers are those of the plain array it views.
    """

    def __array_ufunc__(self, ufunc: Any, method: str, *inputs: Any, **kwargs: Any) -> Any:
        COUNTER.enter()
        try:
            if "out" in kwargs:
                kwargs["out"] = _plain(kwargs["out"])
            return _counted(getattr(ufunc, method)(*_plain(inputs), **kwargs))
        finally:
            COUNTER.leave()

    def __array_function__(self, func: Any, types: Any, args: Any, kwargs: Any) -> Any:
        COUNTER.enter()
        try:
            return _counted(func(*_plain(args), **{k: _plain(v) for k, v in kwargs.items()}))
        finally:
            COUNTER.leave()

    def __getitem__(self, key: Any) -> Any:
        COUNTER.enter()
        try:
            return _counted(self.view(np.ndarray)[_plain(key)])
        finally:
            COUNTER.leave()

    def __setitem__(self, key: Any, value: Any) -> None:
        COUNTER.enter()
        try:
            self.view(np.ndarray)[_plain(key)] = _plain(value)
        finally:
            COUNTER.leave()


class _CountedCallable:
    """A numpy function or ufunc that counts its calls (and its ufunc methods' calls)."""

    def __init__(self, fn: Any) -> None:
        self._fn = fn

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        COUNTER.enter()
        try:
            return _counted(self._fn(*args, **kwargs))
        finally:
            COUNTER.leave()

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._fn, name)
        if name in ("reduce", "accumulate", "outer", "at", "reduceat"):
            return _CountedCallable(value)
        return value


def _namespace_callables() -> dict[str, Any]:
    """The functions and ufuncs of the ``numpy`` namespace (not its types or modules)."""
    out = {}
    for name in dir(np):
        if name.startswith("_"):
            continue
        value = getattr(np, name)
        if isinstance(value, np.ufunc) or (callable(value) and not isinstance(value, type)):
            out[name] = value
    return out


@contextlib.contextmanager
def counting_numpy() -> Iterator[Counter]:
    """Every function and ufunc of the ``numpy`` namespace counted while inside; the counter
    (started at 0) is given.
    """
    originals = _namespace_callables()
    COUNTER.calls, COUNTER.depth = 0, 0
    for name, fn in originals.items():
        setattr(np, name, _CountedCallable(fn))
    try:
        yield COUNTER
    finally:
        for name, fn in originals.items():
            setattr(np, name, fn)


def count_arrays(obj: Any, _seen: set[int] | None = None, _depth: int = 0) -> None:
    """Turn the arrays ``obj`` holds (in its attributes, and in the lists, dicts and objects of
    this project they hold, four levels deep) into :class:`CountedArray` views, in place.
    """
    seen = set() if _seen is None else _seen
    if id(obj) in seen or _depth > 4:
        return
    seen.add(id(obj))

    def counted(value: Any) -> Any:
        if type(value) is np.ndarray:
            return value.view(CountedArray)
        if _ours(value):
            count_arrays(value, seen, _depth + 1)
        return value

    for key, value in list(getattr(obj, "__dict__", {}).items()):
        if isinstance(value, list):
            value[:] = [counted(v) for v in value]
        elif isinstance(value, dict):
            value.update({k: counted(v) for k, v in value.items()})
        else:
            object.__setattr__(obj, key, counted(value))


def _ours(value: Any) -> bool:
    return hasattr(value, "__dict__") and type(value).__module__.startswith(
        ("auv_ftc_ros", "auv_plant_sim", "auv_msgs_py")
    )
