"""What the controller sees (auv_plant_sim/navigation.py): each error of the model on its own,
seeded streams, live changes, and the graph (the truth and the measurement on their topics, a
navigation fault set live in a real-time run). A batch's runs as their single runs: test_batch.
"""

from __future__ import annotations

import json
import math
import os
import signal

import numpy as np
import pytest

from auv_ftc_ros.builders.offline import configure, run_offline
from auv_ftc_ros.builders.scenario import Scenario
from auv_plant_sim.navigation import (
    QUANTITIES,
    NavFault,
    NavigationModel,
    NavigationSpec,
    NavQuantity,
)
from conftest import fresh_domain, long_sil_run, param_set, wait_simulated
from test_fault_time import assert_live_fault_measured

TS = 0.01


def _spec(seed: int = 1, **by_quantity: NavQuantity) -> NavigationSpec:
    return NavigationSpec(tuple(by_quantity.get(q, NavQuantity()) for q in QUANTITIES), seed=seed)


def _measure(model: NavigationModel, truth: np.ndarray) -> np.ndarray:
    """``truth`` (samples, 6) through the model of one run: (samples, 6)."""
    return np.array([model.measure(k, k * TS, row)[:, 0] for k, row in enumerate(truth)])


def _ramp(samples: int) -> np.ndarray:
    t = np.arange(samples) * TS
    return np.stack([t, 2 * t, 0.1 * np.sin(t), 1 + 0 * t, 0 * t, 0.01 * t], axis=1)


def test_each_error_alone_is_what_its_parameter_says():
    truth = _ramp(4000)
    noisy = _measure(NavigationModel([_spec(x=NavQuantity(noise=0.5))], TS), truth)
    assert np.std(noisy[:, 0] - truth[:, 0]) == pytest.approx(0.5, rel=0.05)
    assert np.array_equal(noisy[:, 1:], truth[:, 1:])  # the other quantities untouched
    late = _measure(NavigationModel([_spec(y=NavQuantity(latency=0.05))], TS), truth)
    assert np.array_equal(late[5:, 1], truth[:-5, 1]) and np.all(late[:5, 1] == truth[0, 1])
    slow = _measure(
        NavigationModel([_spec(u=NavQuantity(rate=2.0))], TS), truth + np.arange(4000)[:, None]
    )
    held = slow[:, 3].reshape(-1, 50)  # 2 Hz at Ts 0.01 s: one update per 50 samples
    assert np.all(held == held[:, :1]) and np.all(np.diff(held[:, 0]) == 50.0)
    lossy = NavigationModel([_spec(r=NavQuantity(dropout=0.2, dropout_burst=5.0))], TS)
    got = _measure(lossy, truth + np.arange(4000)[:, None])
    stale = np.mean(got[:, 5] != truth[:, 5] + np.arange(4000))  # held: lost updates
    assert 0.4 < stale < 0.7  # 0.2 of the updates start a loss of 5 on average: about 1/2
    biased = _measure(
        NavigationModel([_spec(psi=NavQuantity(bias_sigma=0.02, bias_tau=1.0))], TS), truth
    )
    err = biased[:, 2] - truth[:, 2]
    assert (
        np.std(err) == pytest.approx(0.02, rel=0.3)
        and abs(np.corrcoef(err[1:], err[:-1])[0, 1]) > 0.95
    )


def test_faults_act_in_their_window():
    faults = [NavFault()] * 6
    faults[0] = NavFault(mode="stuck", start=1.0, duration=1.0)
    faults[2] = NavFault(mode="bias", start=1.0, value=0.3)
    faults[3] = NavFault(mode="drift", start=2.0, value=0.1)
    spec = NavigationSpec((NavQuantity(),) * 6, tuple(faults), seed=1)
    truth = _ramp(400)
    got = _measure(NavigationModel([spec], TS), truth)
    assert np.all(got[100:200, 0] == truth[99, 0]) and np.array_equal(got[200:, 0], truth[200:, 0])
    assert np.allclose(got[100:, 2] - truth[100:, 2], 0.3) and np.allclose(
        got[:100, 2], truth[:100, 2], rtol=0, atol=1e-15
    )
    t = np.arange(400) * TS
    assert np.allclose(got[200:, 3] - truth[200:, 3], 0.1 * (t[200:] - 2.0))


def test_a_seed_is_a_stream():
    truth = _ramp(600)
    q = NavQuantity(noise=0.1, outlier=0.05, outlier_size=2.0, dropout=0.1)
    a, b, c = (_measure(NavigationModel([_spec(seed=s, x=q)], TS), truth) for s in (1, 1, 2))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    both = NavigationModel([_spec(seed=1, x=q), _spec(seed=2, x=q)], TS)
    pair = np.array([both.measure(k, k * TS, row)[:, :] for k, row in enumerate(truth)])
    assert np.array_equal(pair[:, :, 0], a) and np.array_equal(pair[:, :, 1], c)


def test_a_live_change_acts_from_the_next_sample():
    """``set_specs`` between samples (the plant node's live parameters): what came before is
    the old error's, the heading stuck from sample 50 holds sample 49's value, and the
    generator goes on (the other quantities' noise is the unchanged run's).
    """
    truth = _ramp(100)
    noisy = _spec(3, psi=NavQuantity(noise=0.01), u=NavQuantity(noise=0.02))
    stuck = NavigationSpec(
        noisy.quantities,
        tuple(NavFault("stuck") if q == "psi" else NavFault() for q in QUANTITIES),
        seed=3,
    )
    unchanged = _measure(NavigationModel([noisy], TS), truth)
    live = NavigationModel([noisy], TS)
    got = [live.measure(k, k * TS, truth[k])[:, 0] for k in range(50)]
    live.set_specs([stuck], 50)
    got += [live.measure(k, k * TS, truth[k])[:, 0] for k in range(50, 100)]
    got_a = np.array(got)
    assert np.array_equal(got_a[:50], unchanged[:50])
    assert np.all(got_a[50:, 2] == unchanged[49, 2]) and unchanged[50, 2] != unchanged[49, 2]
    assert np.array_equal(got_a[:, 3], unchanged[:, 3])  # the same draws for u


def test_a_longer_latency_set_live_reaches_back_to_what_the_model_still_holds():
    truth = _ramp(60)
    live = NavigationModel([_spec()], TS)  # the truth at once: one sample held
    got = [live.measure(k, k * TS, truth[k])[:, 0] for k in range(20)]
    live.set_specs([_spec(x=NavQuantity(latency=5 * TS))], 20)
    got += [live.measure(k, k * TS, truth[k])[:, 0] for k in range(20, 60)]
    x = np.array(got)[:, 0]
    assert np.array_equal(x[:20], truth[:20, 0])
    assert np.all(x[20:25] == truth[19, 0])  # older than it held: the oldest it has
    assert np.array_equal(x[25:], truth[20:55, 0])  # then 5 samples late


def test_the_controller_reads_the_measurement_and_the_metrics_score_the_truth():
    s = configure(Scenario.load("paper"), duration=2.0, overrides=["plant.navigation.x.noise=1.0"])
    series = run_offline(s).result.series
    assert np.std(series["nav_x"] - series["x"]) == pytest.approx(1.0, rel=0.15)
    truth = run_offline(configure(Scenario.load("paper"), duration=2.0)).result.series
    assert not np.array_equal(series["mu_u"], truth["mu_u"])  # the noise moves the command
    assert math.isclose(series["x"][0], truth["x"][0])  # the record holds the truth


def test_a_heading_stuck_set_live_in_a_real_time_run_acts_at_once_and_is_recorded(tmp_path):
    """``auv-ftc param set /plant navigation.psi.fault.mode stuck`` on a real-time graph with
    the nav_grade navigation: the heading the controller reads (nav_psi, from the bag's
    auv/odometry) holds from one sample on to the end while the truth (auv/truth/odometry)
    turns, and the run's fault timeline says when it was set.
    """
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    nav = ("--set", "plant.navigation.preset=nav_grade")
    with long_sil_run(tmp_path, "--mode", "realtime", "--no-figures", *nav, env=env) as proc:
        wait_simulated(env, 0.5)
        param_set(env, "/plant", "navigation.psi.fault.mode", "stuck")
        wait_simulated(env, 1.0)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=180)
    assert proc.returncode == 130, err
    s = np.load(tmp_path / "timeseries.npz")
    psi, truth = s["nav_psi"], s["psi"]
    k = len(psi) - int(np.argmax(psi[::-1] != psi[-1]))  # the first sample of the last value
    assert 0 < k < len(psi) - 50, (k, len(psi))  # stuck from k on, for the second waited
    assert np.all(psi[1:k] != psi[: k - 1])  # before: a new heading every sample
    assert np.ptp(truth[k:]) > 0.0
    timeline = json.loads((tmp_path / "fault_timeline.json").read_text())
    [ev] = [e for e in timeline if "navigation.psi.fault.mode=stuck" in e["what"]]
    assert abs(ev["t"] - float(s["t"][k])) <= 0.5, (ev, float(s["t"][k]))
    # measured as a fault from sample k + 1, the first it acted on: a stuck heading is the
    # last one delivered, sample k's
    assert_live_fault_measured(tmp_path, float(s["t"][k + 1]))
