"""The command path of every run of a batch: :class:`auv_ftc_ros.core.command_path.CommandPath`'s
sample (link, then fail-safe or chain) on arrays over the runs. No law is here: the link's is
:class:`auv_ftc_ros.core.link.LinkLaw`, the chain's the single-run chain's modules; what is here
is the choice between the chain's output and ``failsafe.tau`` per run.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_ftc_ros.core.batch.chain import BatchChain, BatchChainOutput, BatchFaultState
from auv_ftc_ros.core.batch.link import BatchLink
from auv_ftc_ros.core.command_path import CommandPath, Delivered, failsafe_output
from auv_ftc_ros.core.link import ideal_record

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class BatchCommandPath:
    """Every run's command path, stepped together.

    Args:
        paths: the runs' single-run paths (their chains' parameters, their links' specs and
            random streams, their fail-safe ``tau``).
        control_period: ``Ts`` (s) of every run.

    """

    def __init__(self, paths: Sequence[CommandPath], control_period: float) -> None:
        self.chain = BatchChain([p.chain for p in paths])
        self.control_period = control_period
        self.link: BatchLink | None
        # ideal wires skip the model; one run whose link models stays models every run's
        self.link = None if all(p.wire for p in paths) else BatchLink([p.link for p in paths])
        self.failsafe_tau = np.array([p.failsafe_tau for p in paths], dtype=float).reshape(-1, 2)

    @property
    def switches(self) -> NDArray[np.int64]:
        """Quantizer output switches per axis and run, shape ``(2, runs)``."""
        return self.chain.switches

    def apply(
        self, k: int, t: float, mu: tuple[FloatArray, FloatArray], active: BoolArray
    ) -> Delivered:
        """Sample ``k`` of every run (only ``active`` runs update their chains' states)."""
        link = self.link
        if link is None:
            return self.chain.apply(t, mu, active), ideal_record(k), False
        rx = link.transfer(k, mu)
        act = self.chain.apply(t, rx.mu, active & ~rx.failsafe)
        act = _failsafe(act, rx.failsafe, self.failsafe_tau)
        return act, (rx.age * self.control_period, *link.stats), rx.failsafe


def _failsafe(act: BatchChainOutput, failsafe: BoolArray, safe: FloatArray) -> BatchChainOutput:
    """:func:`auv_ftc_ros.core.command_path.failsafe_output` for the runs whose link fails safe
    (their chains did not step).
    """
    if not failsafe.any():
        return act
    fs = failsafe_output((0.0, 0.0))  # what the chain's signals read when it fails safe

    def pick(value: Any, other: Any) -> Any:
        return np.where(failsafe, other, value)

    faults = tuple(
        BatchFaultState(pick(f.gamma, h.gamma), pick(f.chi, h.chi), pick(f.locked, h.locked))
        for f, h in zip(act.faults, fs.faults, strict=True)
    )
    return BatchChainOutput(
        (pick(act.q[0], fs.q[0]), pick(act.q[1], fs.q[1])),
        (pick(act.dead_zone[0], fs.dead_zone[0]), pick(act.dead_zone[1], fs.dead_zone[1])),
        (pick(act.tau[0], safe[:, 0]), pick(act.tau[1], safe[:, 1])),
        (faults[0], faults[1]),
    )
