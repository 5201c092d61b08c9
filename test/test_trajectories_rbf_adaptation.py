import math

import numpy as np
import pytest

from auv_ftc_ros.core.adaptation import CubicLeakLaw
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
        assert np.subtract(p.pos, m.pos) / (2 * h) == pytest.approx(s.vel, abs=1e-5)
        assert np.subtract(p.vel, m.vel) / (2 * h) == pytest.approx(s.acc, abs=1e-4)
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


def test_implicit_step_solves_backward_euler_over_many_decades():
    """theta+ = theta + Ts g (p - k1 theta+ - k3 theta+^3): the residual of the closed form."""
    rng = np.random.default_rng(0)
    ts = 0.01
    laws = [(120.0, 0.005, 1e-8), (120.0, 0.005, 0.005), (18.0, 0.02, 0.1), (1e3, 1.0, 1e3)]
    for gain, k1, k3 in [*laws, (20.0, 0.05, 0.0)]:
        law = CubicLeakLaw(gain, k1, k3, ts, "implicit")
        a, b = gain * ts * k3, 1.0 + gain * ts * k1
        theta0 = rng.normal(size=(2, 25)) * 10.0 ** rng.integers(-8, 8, size=(2, 25))
        left, right = (0.7, -1.3), rng.normal(size=25) * 10.0 ** rng.integers(-8, 8, size=25)
        theta = theta0.copy()
        law.step_outer(theta, left, right, np.empty((2, 25)))
        c = theta0 + gain * ts * np.multiply.outer(left, right)
        assert np.all(np.abs(a * theta**3 + b * theta - c) <= 1e-10 * np.maximum(1.0, np.abs(c)))
        # the matrix law is the scalar law element by element
        for i in range(2):
            for j in range(25):
                x = law.step(float(theta0[i, j]), left[i] * float(right[j]))
                assert x == pytest.approx(theta[i, j], rel=1e-12, abs=1e-300)


def test_implicit_law_is_stable_where_euler_explodes():
    """theta' = g (p - k1 theta - k3 theta^3) with a stiff cubic leak and a large drive."""
    g, k1, k3, ts = 120.0, 0.005, 0.005, 0.01
    euler, implicit = CubicLeakLaw(g, k1, k3, ts, "euler"), CubicLeakLaw(g, k1, k3, ts, "implicit")
    th_e = th_i = 0.0
    for _ in range(20):
        th_e = euler.step(th_e, 3000.0)
        th_i = implicit.step(th_i, 3000.0)
    assert not math.isfinite(th_e) or abs(th_e) > 1e10
    # the implicit step converges to the fixed point p = k1 theta + k3 theta^3
    assert k1 * th_i + k3 * th_i**3 == pytest.approx(3000.0, rel=1e-6)
    # euler is the textbook step, scalar and matrix alike
    th, p = 0.7, -3.0
    assert euler.step(th, p) == pytest.approx(th + ts * g * (p - k1 * th - k3 * th**3), rel=1e-14)
    w = np.full((2, 3), th)
    euler.step_outer(w, (1.0, 2.0), np.array([p, 0.0, 1.0]), np.empty((2, 3)))
    assert w[1, 0] == pytest.approx(th + ts * g * (2.0 * p - k1 * th - k3 * th**3), rel=1e-14)
    with pytest.raises(ValueError, match="integrator"):
        CubicLeakLaw(g, k1, k3, ts, "rk4")
