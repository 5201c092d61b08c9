"""Counting numpy calls (auv_ftc_ros.bench.numpy_calls, `auv-ftc bench campaign --breakdown`)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from auv_ftc_ros.bench.numpy_calls import CountedArray, count_arrays, counting_numpy


def test_each_kind_of_numpy_call_counts_once_and_changes_no_number():
    values = np.linspace(-2.0, 2.0, 7)
    holder = SimpleNamespace(a=values.copy(), parts=[values.copy()])
    count_arrays(holder)
    assert type(holder.a) is CountedArray and type(holder.parts[0]) is CountedArray
    full, cos = np.full, np.cos
    with counting_numpy() as counter:
        assert np.full is not full and np.cos is not cos  # counting stand-ins
        x = holder.a * 2.0 + np.cos(holder.a)  # multiply, cos (its ufunc not again), add
        assert counter.calls == 3
        y = np.clip(x, -1.0, 1.0)  # one call, whatever it calls inside
        assert counter.calls == 4
        z = y[2:5]  # indexing
        holder.parts[0][0] = 5.0  # and assignment
        assert counter.calls == 6
        w = np.full(3, 1.5) - z  # a new array counts, and so does what is done with it
        assert counter.calls == 8
        total = np.add.reduce(w)  # a ufunc's method
        assert counter.calls == 9
    assert np.full is full and np.cos is cos  # the namespace restored
    plain = np.clip(values * 2.0 + np.cos(values), -1.0, 1.0)
    assert np.array_equal(np.asarray(y), plain)
    assert total == np.add.reduce(np.full(3, 1.5) - plain[2:5])
    assert holder.parts[0][0] == 5.0 and values[0] == -2.0  # a view of the copy, not of values
