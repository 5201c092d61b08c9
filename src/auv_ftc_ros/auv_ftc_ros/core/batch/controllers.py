"""The controllers for many runs at once. Every law is written once against
:class:`auv_ftc_ros.core.ops.Ops` (fxtnn (19)-(29), the baseline, LOS-PID, open loop, every
plug-in): its batch form is one instance of the same law whose gains are ``(n,)`` arrays over
the runs (:mod:`auv_ftc_ros.core.batch.stacking`), computing on arrays
(:func:`auv_ftc_ros.core.ops.array_ops`), and :class:`LawBatch` is what the batch loop calls.

``compute`` returns the commands and a mask of the runs whose command is not finite (the single
run raises :class:`auv_msgs_py.errors.SimulationDiverged` there), with the reason per run. A
run that has ended (diverged, or past its duration) is still computed with the others; the
loop reads nothing of it any more.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from auv_ftc_ros.core.batch.reference import BatchRefSample
from auv_ftc_ros.core.batch.stacking import per_run
from auv_ftc_ros.core.controllers.base import State

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Pair = tuple[FloatArray, FloatArray]


class BatchOutput(NamedTuple):
    """Commands and internals of every run, and which runs diverged at this sample."""

    mu: Pair
    internals: dict[str, Pair]
    bad: BoolArray


def run_internals(out: BatchOutput, i: int) -> dict[str, tuple[float, float]]:
    """Run ``i``'s internals as the single-run controller reports them."""
    return {k: (float(a[i]), float(b[i])) for k, (a, b) in out.internals.items()}


class LawBatch:
    """A law instance on arrays over ``n`` runs, as the batch loop calls it.

    Args:
        law: the law, built with :func:`auv_ftc_ros.core.ops.array_ops` and stacked gains.
        n: the number of runs.
        name: the controller's name, for the reason of a divergence.
        reason: the law's words for a divergence from one run's internals (default: the name).

    """

    def __init__(
        self,
        law: Any,
        n: int,
        name: str,
        reason: Callable[[Mapping[str, tuple[float, ...]]], str] | None = None,
    ) -> None:
        self.law, self.n, self.name, self._reason = law, n, name, reason

    def reset(self) -> None:
        """Every run's initial state."""
        self.law.reset()

    def compute(
        self, t: float, state: Sequence[Any], ref: BatchRefSample, active: BoolArray
    ) -> BatchOutput:
        """The law for every run; runs whose command is not finite are marked ``bad``.

        Raises:
            ValueError: the law cannot run on arrays (it branches on a value).

        """
        try:
            out = self.law.compute(t, State(*state), ref)
        except (TypeError, ValueError) as exc:  # "truth value of an array is ambiguous" ...
            raise ValueError(f"{self.name} cannot run on arrays: {exc}") from None
        n = self.n
        mu = (per_run(out.mu[0], n), per_run(out.mu[1], n))
        internals = {name: (per_run(a, n), per_run(b, n)) for name, (a, b) in out.internals.items()}
        bad = ~(np.isfinite(mu[0]) & np.isfinite(mu[1]))
        return BatchOutput(mu, internals, bad)

    def reason(self, i: int, out: BatchOutput) -> str:
        """Why run ``i``'s command is not finite, in the single-run controller's words."""
        if self._reason is None:
            return f"{self.name} output mu is non-finite"
        return self._reason(run_internals(out, i))


class BatchController(Protocol):
    """What the batch loop asks of the runs' controllers."""

    def reset(self) -> None:
        """Every run's initial state."""

    def compute(
        self, t: float, state: Sequence[FloatArray], ref: BatchRefSample, active: BoolArray
    ) -> BatchOutput:
        """Commands of every run, and every run's state advanced."""

    def reason(self, i: int, out: BatchOutput) -> str:
        """Why run ``i``'s command is not finite."""


def batch_controller(ctls: Sequence[Any]) -> BatchController:
    """The batch form of the runs' controllers (all of one type): its ``batch_form``.

    Raises:
        ValueError: controllers of different types, or one without a batch form.

    """
    kinds = {type(c) for c in ctls}
    if len(kinds) != 1:
        raise ValueError("the runs of a batch share the controller type")
    kind = kinds.pop()
    batch_form = getattr(kind, "batch_form", None)
    if batch_form is None:
        raise ValueError(f"no batch form of {kind.__name__}")
    form: BatchController = batch_form(ctls)
    return form
