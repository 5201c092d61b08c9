"""Where the offline loop's time goes (``auv-ftc bench sim --breakdown``).

Each component is replayed alone on a finished run's inputs: the controller on the recorded
measurements and references, the actuator chain on the recorded commands, the plant on the
recorded torques. The components are deterministic, so a replay repeats the run's arithmetic
exactly (checked: the replayed outputs must equal the recorded ones), and timing a component in
a loop of its own needs no timer inside the closed loop. What the sum leaves of the loop's wall
time is the rest: the loop's own work (recording a row per sample, about 1.5 us) and, mostly,
the components running slower interleaved than alone (caches, CPython's inline caches).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from auv_ftc_ros.offline import OfflineRun, build_all
from auv_plant_sim.model import measured_state


@dataclass(frozen=True)
class Breakdown:
    """Mean wall time per control period (microseconds) of each part of the offline loop."""

    plant_us: float
    controller_us: float
    chain_us: float
    reference_us: float
    measurement_us: float
    rest_us: float
    steps: int
    substeps: int

    @property
    def total_us(self) -> float:
        """The loop's wall time per control period."""
        return (
            self.plant_us
            + self.controller_us
            + self.chain_us
            + self.reference_us
            + self.measurement_us
            + self.rest_us
        )

    def line(self) -> str:
        """One human line, largest first."""
        parts = {
            f"plant ({self.substeps} RK4 steps)": self.plant_us,
            "controller": self.controller_us,
            "actuator chain": self.chain_us,
            "reference": self.reference_us,
            "measurement": self.measurement_us,
            "rest (loop, interleaving)": self.rest_us,
        }
        body = ", ".join(
            f"{name} {us:.1f} us"
            for name, us in sorted(parts.items(), key=lambda kv: kv[1], reverse=True)
        )
        return f"per control period: {body}; total {self.total_us:.1f} us"


def _timed(fn: Callable[[int], object], n: int) -> float:
    t0 = time.perf_counter()
    for k in range(n):
        fn(k)
    return (time.perf_counter() - t0) / n * 1e6


def breakdown(run: OfflineRun) -> Breakdown:
    """Replay each component of ``run`` alone (fresh parts from its scenario) and time it.

    Raises:
        RuntimeError: if a replay does not reproduce the run (then the timings would not be of
            the same arithmetic), or the run diverged.

    """
    if run.result.diverged:
        raise RuntimeError("cannot break down a run that diverged (it stopped early)")
    s = run.result.series
    n = len(s["t"])
    ts = run.result.control_period_s
    parts = build_all(run.scenario)
    t = s["t"].tolist()
    states = np.column_stack([s[k] for k in ("x", "y", "psi", "u", "v", "r")]).tolist()
    mus = np.column_stack([s["mu_u"], s["mu_r"]]).tolist()
    taus = np.column_stack([s["tau_u"], s["tau_r"]]).tolist()

    traj, ctl, chain, plant = parts.trajectory, parts.controller, parts.chain, parts.plant
    refs: list[object] = [None] * n

    def reference(k: int) -> None:
        refs[k] = traj.sample(t[k])

    outs: list[tuple[float, float]] = [(math.nan, math.nan)] * n

    def controller(k: int) -> None:
        outs[k] = ctl.compute(t[k], states[k], refs[k]).mu  # type: ignore[arg-type]

    applied: list[tuple[float, float]] = [(math.nan, math.nan)] * n

    def actuator_chain(k: int) -> None:
        applied[k] = chain.apply(t[k], mus[k]).tau

    sim_states: list[list[float]] = [[]] * n

    def plant_step(k: int) -> None:
        plant.step(taus[k], ts)
        sim_states[k] = plant.state_list()

    def measurement(k: int) -> None:
        measured_state(sim_states[k])

    us_ref = _timed(reference, n)
    us_ctl = _timed(controller, n)
    us_chain = _timed(actuator_chain, n)
    us_plant = _timed(plant_step, n)
    us_meas = _timed(measurement, n)
    if outs != [tuple(m) for m in mus] or applied != [tuple(a) for a in taus]:
        raise RuntimeError("the replay did not reproduce the run: timings would not be comparable")
    rest = run.result.wall_time_s / n * 1e6 - (us_ref + us_ctl + us_chain + us_plant + us_meas)
    return Breakdown(
        plant_us=us_plant,
        controller_us=us_ctl,
        chain_us=us_chain,
        reference_us=us_ref,
        measurement_us=us_meas,
        rest_us=max(rest, 0.0),
        steps=n,
        substeps=plant.substeps(ts),
    )
