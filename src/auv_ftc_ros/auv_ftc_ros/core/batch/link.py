"""The command link of every run: :class:`auv_ftc_ros.core.link.LinkLaw`, the single-run link's
decisions, on arrays over the runs.

What is batch-only here is below the law. Each run keeps its own generator and draws the same
blocks of rows as the single-run model, so a run's decisions do not depend on the other runs of
its batch. Messages in flight live in a ring per run, indexed by arrival sample modulo a size
larger than the longest flight (delay, jitter, reordering and the duplicate's extra sample), so
two arrivals never share a slot (the single-run link keeps a dict: its delays may change live).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_ftc_ros.core.batch.stacking import shared, stacked
from auv_ftc_ros.core.link import DRAW_BLOCK, DRAWS, LinkLaw, LinkModel, max_delay_samples
from auv_ftc_ros.core.ops import array_ops

FloatArray = NDArray[np.float64]


class BatchLink(LinkLaw):
    """Every run's link, stepped together (see the module docstring)."""

    def __init__(self, links: Sequence[LinkModel]) -> None:
        self.n = n = len(links)
        self.ops = array_ops(n)
        self.control_period = ts = shared((lk.control_period for lk in links), "the control period")
        specs = [lk.spec for lk in links]
        self.spec = stacked(specs, flags_per_run=True)
        self.rngs = [lk.rng for lk in links]
        self.size = max(max_delay_samples(s, ts) for s in specs) + 1
        self.ring_arrival = np.full((n, self.size), -1, dtype=np.int64)
        self.ring_stamp = np.zeros((n, self.size), dtype=np.int64)
        self.ring_mu = np.zeros((n, self.size, 2))
        self.ring_copy = np.zeros((n, self.size), dtype=bool)
        self.block = np.empty((n, DRAW_BLOCK, DRAWS))
        self.row = DRAW_BLOCK
        self.reset_state()

    def _fill(self, value: float | int) -> Any:
        return np.full(self.n, value)

    def _draws(self) -> tuple[Any, Any, Any, Any, Any]:
        if self.row == DRAW_BLOCK:
            for i, rng in enumerate(self.rngs):
                self.block[i] = rng.random((DRAW_BLOCK, DRAWS))
            self.row = 0
        r = self.block[:, self.row, :]
        self.row += 1
        return r[:, 0], r[:, 1], r[:, 2], r[:, 3], r[:, 4]

    def _put(self, send: Any, arrival: Any, stamp: int, mu: tuple[Any, Any], copy: bool) -> None:
        idx = np.flatnonzero(send)
        a = arrival[idx].astype(np.int64)
        slot = a % self.size
        superseded = (self.ring_arrival[idx, slot] == a) & ~self.ring_copy[idx, slot]
        self.late[idx[superseded]] += 1
        self.ring_arrival[idx, slot] = a
        self.ring_stamp[idx, slot] = stamp
        self.ring_mu[idx, slot, 0] = mu[0][idx]
        self.ring_mu[idx, slot, 1] = mu[1][idx]
        self.ring_copy[idx, slot] = copy

    def _take(self, k: int) -> tuple[Any, Any, tuple[Any, Any], Any]:
        slot = k % self.size
        have = self.ring_arrival[:, slot] == k
        self.ring_arrival[have, slot] = -1
        mu = self.ring_mu[:, slot]
        return (
            have,
            self.ring_stamp[:, slot].copy(),
            (mu[:, 0].copy(), mu[:, 1].copy()),
            (self.ring_copy[:, slot].copy()),
        )
