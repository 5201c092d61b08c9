"""The command link of every run (:class:`auv_ftc_ros.core.link.LinkModel`), as arrays.

Each run keeps its own generator and draws the same blocks of rows as the single-run model, so a
run's decisions do not depend on the other runs of its batch. Messages in flight live in a ring
per run, indexed by arrival sample modulo a size larger than the longest flight (delay, jitter,
reordering and the duplicate's extra sample), so two arrivals never share a slot.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from auv_ftc_ros.core.link import (
    DRAW_BLOCK,
    DRAWS,
    GRID_EPS,
    LINK_POLICIES,
    REORDER_SAMPLES,
    LinkModel,
    delay_samples,
    max_delay_samples,
)

ZERO, FAILSAFE = LINK_POLICIES.index("zero"), LINK_POLICIES.index("failsafe")
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


class BatchLinkOutput(NamedTuple):
    """The receive side's decision at one sample, per run."""

    mu: tuple[FloatArray, FloatArray]
    failsafe: BoolArray
    age: IntArray


class BatchLink:
    """Every run's link, stepped together (see the module docstring)."""

    def __init__(self, links: Sequence[LinkModel]) -> None:
        self.n = n = len(links)
        periods = {lk.control_period for lk in links}
        if len(periods) != 1:
            raise ValueError("the runs of a batch share the control period")
        self.ts = ts = periods.pop()
        specs = [lk.spec for lk in links]

        def col(values: Sequence[float]) -> FloatArray:
            return np.array(values, dtype=float)

        self.loss = col([s.loss for s in specs])
        self.burst = np.array([s.burst.enabled for s in specs])
        self.p_gb = col([s.burst.p_good_bad for s in specs])
        self.p_bg = col([s.burst.p_bad_good for s in specs])
        self.l_good = col([s.burst.loss_good for s in specs])
        self.l_bad = col([s.burst.loss_bad for s in specs])
        self.delay = np.array([delay_samples(s.delay, ts) for s in specs], dtype=np.int64)
        self.jitter = col([s.jitter for s in specs])
        self.duplicate = col([s.duplicate for s in specs])
        self.reorder = col([s.reorder for s in specs])
        self.policy = np.array([LINK_POLICIES.index(s.policy) for s in specs])
        self.failsafe_samples = np.array([s.failsafe_samples for s in specs], dtype=np.int64)
        self.rngs = [lk.rng for lk in links]
        self.size = max(max_delay_samples(s, ts) for s in specs) + 1
        self.ring_arrival = np.full((n, self.size), -1, dtype=np.int64)
        self.ring_stamp = np.zeros((n, self.size), dtype=np.int64)
        self.ring_mu = np.zeros((n, self.size, 2))
        self.ring_copy = np.zeros((n, self.size), dtype=bool)
        self.block = np.empty((n, DRAW_BLOCK, DRAWS))
        self.row = DRAW_BLOCK
        self.bad = np.zeros(n, dtype=bool)
        self.last_stamp = np.full(n, -1, dtype=np.int64)
        self.last_mu = np.zeros((n, 2))
        self.missing = np.zeros(n, dtype=np.int64)
        self.sent = np.zeros(n, dtype=np.int64)
        self.delivered = np.zeros(n, dtype=np.int64)
        self.lost = np.zeros(n, dtype=np.int64)
        self.late = np.zeros(n, dtype=np.int64)
        self.duplicated = np.zeros(n, dtype=np.int64)

    @property
    def stats(self) -> tuple[IntArray, IntArray, IntArray, IntArray, IntArray]:
        """``sent, delivered, lost, late, duplicated`` per run (cumulative)."""
        return self.sent, self.delivered, self.lost, self.late, self.duplicated

    def _draws(self) -> FloatArray:
        if self.row == DRAW_BLOCK:
            for i, rng in enumerate(self.rngs):
                self.block[i] = rng.random((DRAW_BLOCK, DRAWS))
            self.row = 0
        r = self.block[:, self.row, :]
        self.row += 1
        return r

    def _put(self, mask: BoolArray, arrival: IntArray, k: int, mu: FloatArray, copy: bool) -> None:
        idx = np.nonzero(mask)[0]
        a = arrival[idx]
        slot = a % self.size
        superseded = (self.ring_arrival[idx, slot] == a) & ~self.ring_copy[idx, slot]
        self.late[idx[superseded]] += 1
        self.ring_arrival[idx, slot] = a
        self.ring_stamp[idx, slot] = k
        self.ring_mu[idx, slot] = mu[idx]
        self.ring_copy[idx, slot] = copy

    def transfer(self, k: int, mu: tuple[FloatArray, FloatArray]) -> BatchLinkOutput:
        """Send every run's command of sample ``k`` and decide what each applies at ``k``."""
        r = self._draws()
        r_loss, r_state, r_jitter, r_dup, r_reorder = (r[:, j] for j in range(DRAWS))
        self.sent += 1
        moved = np.where(self.bad, r_state >= self.p_bg, r_state < self.p_gb)
        self.bad = np.where(self.burst, moved, self.bad)
        p_loss = np.where(self.burst, np.where(self.bad, self.l_bad, self.l_good), self.loss)
        lost = r_loss < p_loss
        self.lost += lost
        jitter = np.maximum(0.0, np.ceil(r_jitter * self.jitter / self.ts - GRID_EPS))
        d = self.delay + jitter.astype(np.int64)
        d = d + np.where(r_reorder < self.reorder, REORDER_SAMPLES, 0)
        m = np.stack(mu, axis=1)
        kept = ~lost
        self._put(kept, k + d, k, m, False)
        dup = kept & (r_dup < self.duplicate)
        self.duplicated += dup
        self._put(dup, k + d + 1, k, m, True)
        slot = k % self.size
        have = self.ring_arrival[:, slot] == k
        fresh = have & (self.ring_stamp[:, slot] > self.last_stamp)
        self.late += have & ~fresh & ~self.ring_copy[:, slot]
        self.delivered += fresh
        self.last_stamp = np.where(fresh, self.ring_stamp[:, slot], self.last_stamp)
        self.last_mu = np.where(fresh[:, None], self.ring_mu[:, slot], self.last_mu)
        self.ring_arrival[have, slot] = -1
        self.missing = np.where(fresh, 0, self.missing + 1)
        zero = (self.policy == ZERO) & ~fresh
        out_u = np.where(zero, 0.0, self.last_mu[:, 0])
        out_r = np.where(zero, 0.0, self.last_mu[:, 1])
        failsafe = (self.policy == FAILSAFE) & ~fresh & (self.missing >= self.failsafe_samples)
        return BatchLinkOutput((out_u, out_r), failsafe, k - self.last_stamp)
