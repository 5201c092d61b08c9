import math

import numpy as np
import pytest

from auv_ftc_ros.core.adaptation import (
    solve_monotone_cubic,
    solve_monotone_cubic_scalar,
    step_cubic_leak,
)
from auv_ftc_ros.core.rbf import RBFBasis
from auv_ftc_ros.core.trajectories import Circle, Lemniscate, StraightLine, WaypointPath

TRAJECTORIES = [
    Circle(),
    StraightLine(start=(1.0, 2.0), heading=0.3, speed=1.5),
    Lemniscate(),
    WaypointPath(((0, 0), (40, 0), (40, 30), (0, 50)), speed=2.0),
]


@pytest.mark.parametrize("traj", TRAJECTORIES, ids=lambda t: type(t).__name__)
def test_analytic_derivatives_match_finite_differences(traj):
    h = 1e-4
    for t in np.linspace(0.5, 60.0, 37):
        p, m = traj.sample(t + h), traj.sample(t - h)
        s = traj.sample(t)
        assert (p.pos - m.pos) / (2 * h) == pytest.approx(s.vel, abs=1e-5)
        assert (p.vel - m.vel) / (2 * h) == pytest.approx(s.acc, abs=1e-4)
        assert np.linalg.norm(s.vel) <= traj.max_speed + 1e-9


def test_paper_circle():
    s = Circle().sample(0.0)
    assert s.pos == pytest.approx([0.0, 100.0])
    assert np.linalg.norm(s.vel) == pytest.approx(2 * math.pi)
    assert Circle().sample(100.0).pos == pytest.approx([0.0, 100.0], abs=1e-9)


def test_waypoints_pass_through_points_and_rest_at_ends():
    pts = ((0, 0), (40, 0), (40, 30), (0, 50))
    w = WaypointPath(pts, speed=2.0)
    knots = np.concatenate(
        [[0.0], np.cumsum(np.linalg.norm(np.diff(np.array(pts), axis=0), axis=1) / 2.0)]
    )
    for k, p in zip(knots, pts, strict=True):
        assert w.sample(k).pos == pytest.approx(p, abs=1e-9)
    assert w.sample(0.0).vel == pytest.approx([0, 0])
    assert w.sample(w.duration + 5).pos == pytest.approx(pts[-1])
    with pytest.raises(ValueError, match="differ"):
        WaypointPath(((0, 0), (0, 0)))


def test_rbf_matches_eq7b():
    b = RBFBasis(64, 2, width=0.7)
    z = np.array([0.3, -0.8])
    direct = np.exp(-np.sum((b.centres - z) ** 2, axis=1) / 0.49)
    assert b(z) == pytest.approx(direct, rel=1e-12)
    assert b.centres.shape == (64, 2)
    assert RBFBasis(64, 3).centres.shape == (64, 3)
    with pytest.raises(ValueError, match="regular grid"):
        RBFBasis(60, 2)


def test_cubic_solver_residual_over_many_decades():
    rng = np.random.default_rng(0)
    for a in (1e-8, 1e-3, 1.0, 1e3):
        b = 1.0 + rng.uniform(0, 2)
        c = np.concatenate([rng.normal(size=50) * 10.0 ** rng.integers(-8, 8, size=50), [0.0]])
        x = solve_monotone_cubic(a, b, c)
        assert np.all(np.abs(a * x**3 + b * x - c) <= 1e-10 * np.maximum(1.0, np.abs(c)))
        for ci, xi in zip(c[:5], x[:5], strict=True):
            assert solve_monotone_cubic_scalar(a, b, float(ci)) == pytest.approx(
                xi, rel=1e-12, abs=1e-300
            )


def test_implicit_law_is_stable_where_euler_explodes():
    """theta' = g (p - k1 theta - k3 theta^3) with a stiff cubic leak and a large drive."""
    g, k1, k3, ts = 120.0, 0.005, 0.005, 0.01
    p = np.array([3000.0])
    th_e = th_i = np.zeros(1)
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(20):
            th_e = step_cubic_leak(th_e, p, g, k1, k3, ts, "euler")
            th_i = step_cubic_leak(th_i, p, g, k1, k3, ts, "implicit")
    assert not np.isfinite(th_e).all() or abs(th_e[0]) > 1e10
    # the implicit step converges to the fixed point p = k1 theta + k3 theta^3
    assert k1 * th_i[0] + k3 * th_i[0] ** 3 == pytest.approx(3000.0, rel=1e-6)
