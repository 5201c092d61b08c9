"""Closed-loop acceptance on the paper's scenario (Section IV, 200 s, Ts 0.01)."""

import numpy as np
import pytest

from conftest import run_scenario


@pytest.fixture(scope="module")
def practical(paper):
    return run_scenario(paper, variant="practical")


def test_practical_variant_tracks(practical):
    m = practical.metrics
    assert m["diverged"] is False and m["simulated_s"] == pytest.approx(200.0)
    assert m["rms_error_m"] <= 0.10
    assert m["settle_time_s"] is not None and m["settle_time_s"] <= 8.0
    assert m["max_error_post_fault_m"] <= 0.5
    assert m["all_finite"] is True
    assert all(np.all(np.isfinite(v)) for v in practical.result.series.values())


def test_practical_variant_sees_the_fault(practical):
    s = practical.result.series
    before, after = s["t"] < 40.0, s["t"] >= 40.0
    assert np.all(s["gamma_u"][before] == 1.0) and np.all(s["gamma_u"][after] == 0.7)
    assert np.all(s["chi_r"][after] == 30.0)
    # eq. (10): applied tau = gamma tau_f + chi, sample by sample
    assert s["tau_u"] == pytest.approx(s["gamma_u"] * s["tau_f_u"] + s["chi_u"])


def test_baseline_runs_side_by_side(paper):
    m = run_scenario(paper, controller="baseline").metrics
    assert m["controller"] == "baseline" and m["diverged"] is False
    assert m["rms_error_m"] is not None and np.isfinite(m["rms_error_m"])
