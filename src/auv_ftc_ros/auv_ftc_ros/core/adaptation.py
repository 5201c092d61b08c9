"""Discrete-time integration of the cubic-leak adaptive laws (27)-(29).

Each law has the element-wise form ``theta' = g (p - k1 theta - k3 theta^3)`` with ``p`` held
over one control period ``Ts``. Two integrators:

- ``euler``: ``theta+ = theta + Ts g (p - k1 theta - k3 theta^3)``, the textbook discretisation.
  It is only stable while ``Ts g (k1 + 3 k3 theta^2) < 2``; with the paper's gains and a large
  initial error the cubic leak makes it explode (docs/controller.md, divergence analysis).
- ``implicit``: backward Euler, ``theta+ = theta + Ts g (p - k1 theta+ - k3 theta+^3)``. The
  right side is monotone in ``theta+``, so the cubic ``a x^3 + b x = c`` (``a = Ts g k3``,
  ``b = 1 + Ts g k1``, ``c = theta + Ts g p``) has one real root, taken in closed form
  (hyperbolic form, no cancellation). Unconditionally stable and it keeps the fixed point of the
  continuous law.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
INTEGRATORS = ("euler", "implicit")


def solve_monotone_cubic(a: float, b: float, c: FloatArray) -> FloatArray:
    """The real root of ``a x^3 + b x = c`` for scalars ``a >= 0``, ``b > 0``, element-wise in c.

    With ``p = b / a`` and ``k = sqrt(p / 3)``, ``x = 2 k sinh(asinh(c / (2 a k^3)) / 3)``
    (substitute ``x = 2 k sinh(u)``: ``x^3 + p x = 2 k^3 sinh(3u)``). asinh and sinh are
    accurate for small arguments, so the linear regime ``x ~ c / b`` keeps full relative
    precision (tested against the residual).
    """
    if a == 0.0:
        return np.asarray(c, dtype=float) / b
    k = math.sqrt(b / (3.0 * a))
    x = np.multiply(c, 1.0 / (2.0 * a * k**3))
    np.arcsinh(x, out=x)
    x *= 1.0 / 3.0
    np.sinh(x, out=x)
    x *= 2.0 * k
    return x


def solve_monotone_cubic_scalar(a: float, b: float, c: float) -> float:
    """Scalar :func:`solve_monotone_cubic` on Python floats (the 2-channel laws)."""
    if a == 0.0:
        return c / b
    k = math.sqrt(b / (3.0 * a))
    return 2.0 * k * math.sinh(math.asinh(c / (2.0 * a * k**3)) / 3.0)


def step_cubic_leak(
    theta: FloatArray, drive: FloatArray, gain: float, k1: float, k3: float, ts: float, method: str
) -> FloatArray:
    """Advance ``theta' = gain (drive - k1 theta - k3 theta^3)`` by ``ts`` (scalar gains)."""
    if method == "euler":
        return theta + ts * gain * (drive - k1 * theta - k3 * theta * theta * theta)
    if method == "implicit":
        g = gain * ts
        return solve_monotone_cubic(g * k3, 1.0 + g * k1, theta + g * drive)
    raise ValueError(f"unknown adaptation integrator {method!r}; expected one of {INTEGRATORS}")


def step_cubic_leak_scalar(
    theta: float, drive: float, gain: float, k1: float, k3: float, ts: float, method: str
) -> float:
    """Scalar :func:`step_cubic_leak`."""
    if method == "euler":
        return theta + ts * gain * (drive - k1 * theta - k3 * theta * theta * theta)
    g = gain * ts
    return solve_monotone_cubic_scalar(g * k3, 1.0 + g * k1, theta + g * drive)
