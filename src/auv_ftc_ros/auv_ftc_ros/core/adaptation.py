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

The closed form: with ``p = b / a`` and ``k = sqrt(p / 3)``,
``x = 2 k sinh(asinh(c / (2 a k^3)) / 3)`` (substitute ``x = 2 k sinh(u)``:
``x^3 + p x = 2 k^3 sinh(3u)``). asinh and sinh are accurate for small arguments, so the linear
regime ``x ~ c / b`` keeps full relative precision (tested against the residual).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
INTEGRATORS = ("euler", "implicit")


class CubicLeakLaw:
    """``theta' = gain (drive - k1 theta - k3 theta^3)`` advanced over one period ``ts``.

    The integrator's constants (those of the closed form above) are computed once: the laws run
    at every control sample.

    Args:
        gain: the law's gain (``Gamma``, ``H_i`` or ``Phi_i``).
        k1: the linear leakage (``sigma_1``, ``Xi_1`` or ``vartheta_1``).
        k3: the cubic leakage (``sigma_2``, ``Xi_2`` or ``vartheta_2``).
        ts: the control period (s).
        method: one of :data:`INTEGRATORS`.

    Raises:
        ValueError: for an unknown method.

    """

    def __init__(self, gain: float, k1: float, k3: float, ts: float, method: str) -> None:
        if method not in INTEGRATORS:
            raise ValueError(
                f"unknown adaptation integrator {method!r}; expected one of {INTEGRATORS}"
            )
        self.method = method
        self._g = g = gain * ts
        self._gk1, self._gk3 = g * k1, g * k3
        a, b = g * k3, 1.0 + g * k1  # implicit: a x^3 + b x = theta + g drive
        self._linear = a == 0.0
        if self._linear:
            self._scale_in, self._scale_out = 1.0, 1.0 / b
        else:
            k = math.sqrt(b / (3.0 * a))
            self._scale_in, self._scale_out = 1.0 / (2.0 * a * k**3), 2.0 * k

    def step(self, theta: float, drive: float) -> float:
        """One period of a scalar law (the 2-channel laws (28), (29))."""
        if self.method == "euler":
            return theta + self._g * drive - self._gk1 * theta - self._gk3 * theta * theta * theta
        c = theta + self._g * drive
        if self._linear:
            return c * self._scale_out
        return self._scale_out * math.sinh(math.asinh(c * self._scale_in) / 3.0)

    def step_outer(
        self, theta: FloatArray, left: tuple[float, ...], right: FloatArray, scratch: FloatArray
    ) -> None:
        """One period of a matrix law with ``drive = left right^T``, in place (law (27)).

        Args:
            theta: the estimate, shape ``(len(left), len(right))``, overwritten.
            left: the drive's left factor (``s2`` in (27)).
            right: the drive's right factor (``phi`` in (27)).
            scratch: a work array of ``theta``'s shape.

        """
        g = self._g
        np.multiply.outer([g * v for v in left], right, out=scratch)  # g drive
        if self.method == "euler":
            theta += scratch - self._gk1 * theta - self._gk3 * theta * theta * theta
            return
        scratch += theta
        if self._linear:
            np.multiply(scratch, self._scale_out, out=theta)
            return
        scratch *= self._scale_in
        np.arcsinh(scratch, out=scratch)
        scratch *= 1.0 / 3.0
        np.sinh(scratch, out=theta)
        theta *= self._scale_out
