"""Radial basis function network, Definition 1, eq. (7): ``f(X) = w*^T phi(X) + kappa`` with
``phi_j(X) = exp(-|X - c_j|^2 / b_j^2)``.
"""

from __future__ import annotations

import functools
import itertools
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class RBFBasis:
    """Gaussian basis on a regular grid of centres over ``[-extent, extent]^dim``.

    ``nodes`` must be a perfect ``dim``-th power (64 = 8^2 = 4^3 = 2^6); all widths are equal.
    A ``width`` array (one per run) makes the basis of a batch of runs: it then takes ``z`` as
    ``dim`` arrays over the runs and returns ``(runs, nodes)``.

    Args:
        nodes: number of basis functions (the paper's 64 per channel).
        dim: input dimension.
        width: ``b_j`` of eq. (7b) (an ``(n,)`` array for a batch).
        extent: half-width of the grid of centres.

    """

    def __init__(self, nodes: int = 64, dim: int = 2, width: Any = 0.5, extent: float = 1.0):
        per_dim = round(nodes ** (1.0 / dim))
        if per_dim**dim != nodes or per_dim < 1:
            raise ValueError(f"{nodes} RBF nodes do not form a regular grid in {dim} dimensions")
        widths = np.asarray(width, dtype=float)
        if not (np.all(widths > 0.0) and np.all(np.isfinite(widths))):
            raise ValueError(f"RBF width must be > 0, got {width!r}")
        axis = np.linspace(-extent, extent, per_dim) if per_dim > 1 else np.zeros(1)
        self.centres = np.array(list(itertools.product(axis, repeat=dim)), dtype=float)
        self.nodes, self.dim, self.batch = nodes, dim, widths.ndim > 0
        self.width: Any = widths if self.batch else float(width)
        expansions = [self._expansion(float(w)) for w in widths.reshape(-1)]
        self._expand = np.array(expansions) if self.batch else expansions[0]

    def _expansion(self, width: float) -> FloatArray:
        """``k |z - c|^2 = -2k c.z + k |c|^2 + k |z|^2``: one product with ``[z, 1, |z|^2]`` per
        call; the rows of ``[-2k c, k |c|^2, k]``, shape ``(nodes, dim + 2)``.
        """
        k = -1.0 / (width * width)
        expand: FloatArray = np.hstack(
            [
                (-2.0 * k) * self.centres,
                k * np.einsum("ij,ij->i", self.centres, self.centres)[:, None],
                np.full((self.nodes, 1), k),
            ]
        )
        return expand

    def __call__(self, z: Any) -> FloatArray:
        """``phi(z)``, eq. (7b); shape ``(nodes,)`` (``(runs, nodes)``), ordered like
        :attr:`centres`.
        """
        if self.batch:
            zn = functools.reduce(np.hypot, z)
            zvec = np.stack([*z, np.ones_like(zn), zn * zn], axis=1)  # (runs, dim + 2)
            arg: FloatArray = np.einsum("njk,nk->nj", self._expand, zvec)
        else:
            zn = math.hypot(*z)
            arg = self._expand @ np.array((*z, 1.0, zn * zn))
        np.minimum(arg, 0.0, out=arg)  # |z - c|^2 >= 0 (guards the rounding of the expansion)
        np.exp(arg, out=arg)
        return arg
