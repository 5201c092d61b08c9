"""References of many runs: ``eta_d``, ``eta_d'``, ``eta_d''`` as arrays over the runs.

The same trajectory for every run is sampled once by the single-run object (exact). Runs with
different circles, lines or lemniscates are sampled by the single-run code itself, on one
instance whose parameters are arrays over the runs (:func:`stacked`, computing with
:func:`auv_ftc_ros.core.ops.array_ops`). Waypoint paths must be the same for every run of a
batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from auv_ftc_ros.core.batch.stacking import per_run, stacked
from auv_ftc_ros.core.ops import ARRAY
from auv_ftc_ros.core.trajectories import Circle, Lemniscate, StraightLine, Trajectory

FloatArray = NDArray[np.float64]


class BatchRefSample(NamedTuple):
    """``eta_d``, ``eta_d'``, ``eta_d''`` per run: pairs of arrays ``(runs,)``."""

    pos: tuple[FloatArray, FloatArray]
    vel: tuple[FloatArray, FloatArray]
    acc: tuple[FloatArray, FloatArray]


class BatchReference:
    """The references of ``n`` runs.

    Raises:
        ValueError: trajectories of different kinds, or different waypoint paths.

    """

    def __init__(self, trajectories: Sequence[Trajectory]) -> None:
        self.n = len(trajectories)
        self.trajectories = list(trajectories)
        kinds = {type(t) for t in trajectories}
        if len(kinds) != 1:
            raise ValueError("the runs of a batch share the kind of trajectory")
        self.kind = kinds.pop()
        self.shared = len({repr(t) for t in trajectories}) == 1
        if not self.shared and self.kind not in (Circle, StraightLine, Lemniscate):
            raise ValueError(f"runs of a batch must share their {self.kind.__name__}")
        self._runs: Any = None if self.shared else stacked(self.trajectories)

    def sample(self, t: float) -> BatchRefSample:
        """Every run's reference at time ``t``."""
        n = self.n
        s = self.trajectories[0].sample(t) if self.shared else self._runs.sample(t, ARRAY)
        return BatchRefSample(
            (per_run(s.pos[0], n), per_run(s.pos[1], n)),
            (per_run(s.vel[0], n), per_run(s.vel[1], n)),
            (per_run(s.acc[0], n), per_run(s.acc[1], n)),
        )
