"""``auv-ftc bench sim``: the offline loop's real-time factor, and where its time goes
(``--breakdown``).

Breakdown:
Each component is replayed alone on a finished run's inputs: the controller on the recorded
measurements and references, the command path on the recorded commands, the plant on the
recorded torques. The components are deterministic, so a replay repeats the run's arithmetic
exactly (checked: the replayed outputs must equal the recorded ones), and timing a component in
a loop of its own needs no timer inside the closed loop. What the sum leaves of the loop's wall
time is the rest: the loop's own work (recording a row per sample, about 1.5 us) and, mostly,
the components running slower interleaved than alone (caches, CPython's inline caches).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from auv_ftc_ros.bench.common import scenario_of
from auv_ftc_ros.builders.offline import OfflineRun, build_all, run_offline
from auv_ftc_ros.core.trajectories import RefSample
from auv_msgs_py.state import measured_state


@dataclass(frozen=True)
class Breakdown:
    """Mean wall time per control period (microseconds) of each part of the offline loop."""

    plant_us: float
    controller_us: float
    command_us: float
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
            + self.command_us
            + self.reference_us
            + self.measurement_us
            + self.rest_us
        )

    def line(self) -> str:
        """One human line, largest first."""
        parts = {
            f"plant ({self.substeps} RK4 steps)": self.plant_us,
            "controller": self.controller_us,
            "command path": self.command_us,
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
    mus = [(a, b) for a, b in zip(s["mu_u"].tolist(), s["mu_r"].tolist(), strict=True)]
    taus = np.column_stack([s["tau_u"], s["tau_r"]]).tolist()

    traj, ctl, command, plant = parts.trajectory, parts.controller, parts.command, parts.plant
    refs: list[RefSample] = [traj.sample(0.0)] * n

    def reference(k: int) -> None:
        refs[k] = traj.sample(t[k])

    outs: list[tuple[float, float]] = [(math.nan, math.nan)] * n

    def controller(k: int) -> None:
        outs[k] = ctl.compute(t[k], states[k], refs[k]).mu

    applied: list[tuple[float, float]] = [(math.nan, math.nan)] * n

    def command_path(k: int) -> None:
        applied[k] = command.apply(k, t[k], mus[k])[0].tau

    sim_states: list[list[float]] = [[]] * n

    def plant_step(k: int) -> None:
        plant.step(taus[k], ts)
        sim_states[k] = plant.state_list()

    def measurement(k: int) -> None:
        measured_state(sim_states[k])

    us_ref = _timed(reference, n)
    us_ctl = _timed(controller, n)
    us_chain = _timed(command_path, n)
    us_plant = _timed(plant_step, n)
    us_meas = _timed(measurement, n)
    if outs != [tuple(m) for m in mus] or applied != [tuple(a) for a in taus]:
        raise RuntimeError("the replay did not reproduce the run: timings would not be comparable")
    rest = run.result.wall_time_s / n * 1e6 - (us_ref + us_ctl + us_chain + us_plant + us_meas)
    return Breakdown(
        plant_us=us_plant,
        controller_us=us_ctl,
        command_us=us_chain,
        reference_us=us_ref,
        measurement_us=us_meas,
        rest_us=max(rest, 0.0),
        steps=n,
        substeps=plant.substeps(ts),
    )


def bench_sim(args: argparse.Namespace) -> int:
    """``auv-ftc bench sim``: real-time factor of the offline loop over ``--repeat`` runs."""
    scenario = scenario_of(args)
    if args.repeat < 1:
        print("auv-ftc bench sim: --repeat must be >= 1", file=sys.stderr)
        return 2
    rtfs, rates = [], []
    for i in range(args.repeat):
        run = run_offline(scenario)
        r = run.result
        steps = len(r.series["t"])
        rtfs.append(r.simulated_s / r.wall_time_s)
        rates.append(steps / r.wall_time_s)
        print(
            f"run {i + 1}/{args.repeat}: {r.simulated_s:.0f} s simulated in {r.wall_time_s:.3f} s "
            f"wall: real-time factor {rtfs[-1]:.1f}, {rates[-1]:.0f} control steps/s"
        )
    print(
        f"bench sim {scenario.name} (Ts {scenario.control_period} s, "
        f"dt {run.metrics['plant_dt_s']} s): real-time factor median {statistics.median(rtfs):.1f} "
        f"best {max(rtfs):.1f}; control steps/s median {statistics.median(rates):.0f}"
    )
    if args.breakdown:
        try:
            print(breakdown(run).line())
        except RuntimeError as exc:
            print(f"bench sim: no breakdown: {exc}", file=sys.stderr)
            return 1
    return 0
