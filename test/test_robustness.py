"""Convergence from other starts than the paper's (issue 10): the yaw-rate damping of the
practical variant and of the baseline, and LOS-PID as the engineer's comparison.

The seeds here were not used to tune anything (the damping was chosen on seeds 1 and 2 of the
start campaign, docs/controller.md section 8).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from auv_ftc_ros.apps.campaign.batch_engine import run_metrics, simulate_scenarios
from auv_ftc_ros.apps.campaign.rows import converged, flatten_metrics, run_scenario
from auv_ftc_ros.apps.campaign.spec import CampaignSpec
from auv_ftc_ros.builders.offline import configure, run_offline
from auv_ftc_ros.builders.scenario import Scenario
from auv_ftc_ros.core.yaw_damping import lateral_damping, reference_turn_rate

LATERAL_START = "plant.initial_state=[0.0, 103.0, 0.0, 0.0, 0.0, 0.0]"  # 3 m beside the circle
NO_FAULT_BEFORE_80 = ["actuator_channel.fault.u.start=80.0", "actuator_channel.fault.r.start=80.0"]


START_CAMPAIGN = {
    "scenario": "paper",
    "duration": 50.0,
    "runs": 64,
    "seed": 11,
    "set": NO_FAULT_BEFORE_80,
    "converge_tol": 0.2,
    "converge_window": [40.0, 50.0],
    "vary": {
        "start_offset": {
            "distance": {"loguniform": [1.0, 50.0]},
            "bearing": {"uniform": [0.0, 6.283185307179586]},
            "heading": {"uniform": [-3.141592653589793, 3.141592653589793]},
        }
    },
}


def start_campaigns(*variants: list[str]) -> list[list[dict[str, Any]]]:
    """The campaign's rows once per variant (extra ``--set``s), the same 64 random starts (1-50 m,
    any bearing and heading) on the paper circle, 50 s, faults after the run; converged = error
    <= 0.2 m over 40-50 s. Every variant's runs in one batch in this process (one of 128 runs
    costs less than two of 64).
    """
    spec = CampaignSpec.from_dict(START_CAMPAIGN)
    base = spec.base_scenario()
    starts = [spec.overrides(spec.draws(run), base) for run in range(spec.runs)]
    scenarios = [run_scenario(spec, [*sets, *extra]) for extra in variants for sets in starts]
    batch = simulate_scenarios(scenarios, spec.window, spec.converge_tol)
    rows = []
    for i in range(len(scenarios)):
        row = {"run": i % spec.runs, **flatten_metrics(run_metrics(batch, i))}
        row |= batch.result.metrics.convergence(i)
        row["converged"] = converged(row, spec.converge_tol)
        rows.append(row)
    return [rows[k * spec.runs : (k + 1) * spec.runs] for k in range(len(variants))]


def window_peak(series: dict[str, np.ndarray], key: str, t0: float, t1: float) -> float:
    sel = (series["t"] >= t0) & (series["t"] <= t1)
    return float(np.max(np.abs(series[key][sel])))


def test_lateral_start_of_the_issue_converges():
    """`auv-ftc sim --scenario paper --duration 80 --set plant.initial_state=[0, 103, 0, ...]`
    used to spin at 8.6 rad/s with 2.1 m RMS error.
    """
    run = run_offline(configure(Scenario.load("paper"), None, None, 80.0, [LATERAL_START]))
    m, s = run.metrics, run.result.series
    assert not m["diverged"]
    assert m["settle_time_s"] is not None and m["settle_time_s"] < 10.0
    err = np.hypot(s["x1"] - s["x_d"], s["y1"] - s["y_d"])
    assert float(np.max(err[s["t"] >= 20.0])) <= 0.2
    assert window_peak(s, "r", 20.0, 80.0) <= 0.5  # no spinning: the circle needs 0.063 rad/s


@pytest.fixture(scope="module")
def starts() -> list[list[dict[str, Any]]]:
    """The start campaign with the practical variant's yaw damping, and without it."""
    return start_campaigns([], ["controller.options.yaw_damping=0.0"])


def test_small_start_campaign_converges_completely(starts):
    damped = starts[0]
    assert len(damped) == 64
    assert all(not r["diverged"] for r in damped)
    assert [r["run"] for r in damped if not r["converged"]] == []
    assert max(r["window_error_max_m"] for r in damped) <= 0.2


def test_ablation_yaw_damping_is_what_makes_the_starts_converge(starts):
    """The same 64 starts without the damping: the spinning limit cycle is back in most."""
    bare = starts[1]
    n_bare = sum(r["converged"] for r in bare)
    assert n_bare <= 48, n_bare  # at most 75 % (10 of 40 in the issue's own test)
    spinning = [r for r in bare if not r["converged"]]
    assert np.median([r["peak_yaw_rate_rad_s"] for r in spinning]) > 5.0


@pytest.mark.parametrize("controller", ["baseline", "los_pid"])
def test_no_yaw_limit_cycle_on_the_paper_scenario(controller):
    """Peak |r| <= 0.5 rad/s over 30-40 s and from 50 s to the end (issue 10)."""
    run = run_offline(configure(Scenario.load("paper"), controller, None, 120.0, []))
    s = run.result.series
    assert not run.metrics["diverged"]
    assert window_peak(s, "r", 30.0, 40.0) <= 0.5
    assert window_peak(s, "r", 50.0, 120.0) <= 0.5


def test_ablation_baseline_without_damping_has_the_limit_cycle():
    """The baseline's yaw damping is what removes its cycle on the paper scenario itself."""
    runs = {
        d: run_offline(
            configure(
                Scenario.load("paper"),
                "baseline",
                None,
                80.0,
                [f"controller.baseline.yaw_damping={d}"],
            )
        )
        for d in (0.0, 1.0)
    }
    assert window_peak(runs[0.0].result.series, "r", 50.0, 80.0) > 2.0
    assert window_peak(runs[1.0].result.series, "r", 50.0, 80.0) <= 0.5
    assert runs[0.0].metrics["rms_error_m"] > 3.0 * runs[1.0].metrics["rms_error_m"]


def test_los_pid_tracks_within_its_tolerance_without_fault_knowledge():
    """LOS-PID on the line (cross current) and the paper circle (after its fault): within
    0.5 m once settled; it reads no fault, dead-zone or quantizer parameter.
    """
    for name in ("line", "paper"):
        run = run_offline(configure(Scenario.load(name), "los_pid", None, 100.0, []))
        s = run.result.series
        err = np.hypot(s["x1"] - s["x_d"], s["y1"] - s["y_d"])
        assert float(np.max(err[s["t"] >= 60.0])) <= 0.5, name


def test_lateral_damping_law():
    """kappa u dz(r - r_d), dz(x) = x - r0 tanh(x / r0): odd in r - r_d, ~zero inside the dead
    band, slope kappa u far outside it, zero at zero speed or gain (docs/controller.md section 8).
    """
    k, r0, u, r_ref = 1.0, 0.5, 6.0, 0.063
    dr = np.array([-5.0, -0.05, 0.0, 0.05, 5.0])
    d = np.array([lateral_damping(u, r_ref + x, r_ref, k, r0) for x in dr])
    assert d == pytest.approx(-d[::-1])
    assert d[2] == 0.0 and abs(d[3]) < 0.01 * k * u * 0.05  # 1 % of an undamped kappa u dr
    assert d[4] == pytest.approx(k * u * (5.0 - r0 * np.tanh(10.0)))
    assert lateral_damping(0.0, 3.0, 0.0, k, r0) == 0.0
    assert lateral_damping(u, 3.0, 0.0, 0.0, r0) == 0.0
    # the reference's own turn rate: the paper circle (radius 100 m, 6.28 m/s) turns at 2 pi / 100
    v, a = 2 * np.pi, (2 * np.pi) ** 2 / 100.0
    assert reference_turn_rate((v, 0.0), (0.0, -a)) == pytest.approx(-2 * np.pi / 100.0)
    assert reference_turn_rate((0.0, 0.0), (1.0, 1.0)) == 0.0
