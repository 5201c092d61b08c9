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

from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_ftc_ros.core.ops import SCALAR, Ops

FloatArray = NDArray[np.float64]
INTEGRATORS = ("euler", "implicit")


class CubicLeakLaw:
    """``theta' = gain (drive - k1 theta - k3 theta^3)`` advanced over one period ``ts``.

    The integrator's constants (those of the closed form above) are computed once: the laws run
    at every control sample. Written once against ``ops``: floats for one run, ``(n,)`` arrays
    of the runs' constants in a batch (:mod:`auv_ftc_ros.core.ops`).

    Args:
        gain: the law's gain (``Gamma``, ``H_i`` or ``Phi_i``).
        k1: the linear leakage (``sigma_1``, ``Xi_1`` or ``vartheta_1``).
        k3: the cubic leakage (``sigma_2``, ``Xi_2`` or ``vartheta_2``); 0: a linear law.
        ts: the control period (s).
        method: one of :data:`INTEGRATORS`.
        ops: the operations to compute with.

    Raises:
        ValueError: for an unknown method.

    """

    def __init__(
        self, gain: Any, k1: Any, k3: Any, ts: float, method: str, ops: Ops = SCALAR
    ) -> None:
        if method not in INTEGRATORS:
            raise ValueError(
                f"unknown adaptation integrator {method!r}; expected one of {INTEGRATORS}"
            )
        self.method, self.ops = method, ops
        self._euler = method == "euler"
        self._sinh, self._asinh = ops.sinh, ops.asinh  # bound once: called at every sample
        self._g = g = gain * ts
        self._gk1, self._gk3 = g * k1, g * k3
        a, b = g * k3, 1.0 + g * k1  # implicit: a x^3 + b x = theta + g drive
        self._linear = linear = a == 0.0
        self._all_linear, self._any_linear = ops.all(linear), ops.any(linear)
        a = ops.where(linear, 1.0, a)  # the linear runs' constants are not used
        k = ops.sqrt(b / (3.0 * a))
        self._scale_in = ops.where(linear, 1.0, 1.0 / (2.0 * a * k**3))
        self._scale_out = ops.where(linear, 1.0 / b, 2.0 * k)
        # the constants of the matrix law, shaped for theta's two axes beyond the runs'
        self._matrix = tuple(
            ops.per_run(q, 2) for q in (self._gk1, self._gk3, self._scale_in, self._scale_out)
        )

    def step(self, theta: Any, drive: Any) -> Any:
        """One period of a scalar law (the 2-channel laws (28), (29))."""
        if self._euler:
            return theta + self._g * drive - self._gk1 * theta - self._gk3 * theta * theta * theta
        c = theta + self._g * drive
        if self._all_linear:
            return c * self._scale_out
        out = self._scale_out * self._sinh(self._asinh(c * self._scale_in) / 3.0)
        return self.ops.where(self._linear, c * self._scale_out, out) if self._any_linear else out

    def step_outer(
        self, theta: FloatArray, left: tuple[Any, ...], right: FloatArray, scratch: FloatArray
    ) -> None:
        """One period of a matrix law with ``drive = left right^T``, in place (law (27)).

        Args:
            theta: the estimate, shape ``(len(left), len(right))`` (a leading axis over the
                runs in a batch), overwritten.
            left: the drive's left factor (``s2`` in (27)).
            right: the drive's right factor (``phi`` in (27)).
            scratch: a work array of ``theta``'s shape.

        """
        g = self._g
        gk1, gk3, scale_in, scale_out = self._matrix
        self.ops.outer([g * v for v in left], right, scratch)  # g drive
        if self._euler:
            theta += scratch - gk1 * theta - gk3 * theta * theta * theta
            return
        scratch += theta
        if self._all_linear:
            np.multiply(scratch, scale_out, out=theta)
            return
        linear = scratch * scale_out if self._any_linear else None
        scratch *= scale_in
        np.arcsinh(scratch, out=scratch)
        scratch *= 1.0 / 3.0
        np.sinh(scratch, out=theta)
        theta *= scale_out
        if linear is not None:
            np.copyto(
                theta, linear, where=np.broadcast_to(self.ops.per_run(self._linear, 2), theta.shape)
            )
