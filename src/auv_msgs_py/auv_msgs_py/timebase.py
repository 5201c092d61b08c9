"""Simulated time on an integer-nanosecond grid.

Every node and the offline loop convert time the same way, ``seconds = ns / 1e9`` (one correctly
rounded division), so a sample time means the same float everywhere and a ``builtin_interfaces/
Time`` stamp carries it exactly.
"""

from __future__ import annotations

import time

NS_PER_S = 1_000_000_000


def to_ns(seconds: float) -> int:
    """Nearest integer nanoseconds."""
    return round(seconds * NS_PER_S)


def whole_steps(period: float, step: float) -> int:
    """How many ``step``s make ``period``, exactly in integer nanoseconds; 0 when that is not a
    positive whole number (the plant integrates whole RK4 steps per control period).
    """
    n = round(period / step)
    return n if n >= 1 and to_ns(period) == n * to_ns(step) else 0


def seconds(ns: int) -> float:
    """Seconds of an integer-nanosecond time."""
    return ns / NS_PER_S


def period_ns(seconds_: float, what: str = "period") -> int:
    """A positive period that must be a whole number of nanoseconds."""
    ns = to_ns(seconds_)
    if ns <= 0 or abs(ns - seconds_ * NS_PER_S) > 1e-3:
        raise ValueError(f"{what} must be a positive whole number of nanoseconds, got {seconds_!r}")
    return ns


def stamp_parts(ns: int) -> tuple[int, int]:
    """``(sec, nanosec)`` of a non-negative integer-nanosecond time, as a ROS stamp holds it."""
    return ns // NS_PER_S, ns % NS_PER_S


def steady_ns() -> int:
    """Now on the steady clock (ns): rclpy's ``STEADY_TIME``, the clock the nodes' timers run
    on (both are ``CLOCK_MONOTONIC``), read without building an rclpy ``Time``: ``Clock.now()``
    costs 3 us in a warm loop and 16 us of CPU per sample in a lock-step node
    (docs/performance.md), this 0.06 us.
    """
    return time.monotonic_ns()
