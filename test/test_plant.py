import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from auv_msgs_py.errors import SimulationDiverged
from auv_msgs_py.hull import Hull
from auv_plant_sim.disturbances import GaussMarkovCurrent, NoDisturbance, PaperSinusoids
from auv_plant_sim.model import (
    hand_acceleration,
    hand_position,
    hand_velocity,
    state_derivative,
)
from auv_plant_sim.simulator import PlantSimulator

P = Hull()


def tau_schedule(t: float) -> np.ndarray:
    """A piecewise-constant input, held per 0.01 s period (what the closed loop does)."""
    k = math.floor(t / 0.01 + 1e-9)
    return np.array([300.0 + 200.0 * math.sin(0.05 * k), 80.0 * math.cos(0.031 * k)])


def test_rk4_matches_tight_solve_ivp():
    x0 = np.array([-20.0, 90.0, -0.0628, 1.0, 0.2, 0.05])
    sim = PlantSimulator(P, x0, PaperSinusoids(), dt=0.001)
    dist = PaperSinusoids()
    states = [x0]
    for k in range(2000):  # 20 s
        sim.step(tau_schedule(k * 0.01), 0.01)
        states.append(sim.state)
    # reference: each hold period integrated separately to 1e-12 with DOP853
    x = x0.copy()
    ref = [x0]
    for k in range(2000):
        tau = tau_schedule(k * 0.01)

        def f(t, s, tau=tau):
            return state_derivative(s, tau, dist.sample(np.array([t]))[0][0], P)

        x = solve_ivp(f, (k * 0.01, (k + 1) * 0.01), x, method="DOP853", rtol=1e-12, atol=1e-12).y[
            :, -1
        ]
        ref.append(x)
    err = np.abs(np.array(states) - np.array(ref)).max(axis=0)
    assert np.all(err < 1e-8), err


def test_current_enters_through_relative_velocity_damping():
    sim = PlantSimulator(P, [0, 0, 0, 0, 0, 0], GaussMarkovCurrent(mean_speed=0.5, sigma=0.0))
    sim.step((0.0, 0.0), 0.01)
    assert sim.last_disturbance == pytest.approx([P.d11 * 0.5, 0.0, 0.0])
    # heading pi/2: the same current is a sway force to starboard (negative y body)
    sim = PlantSimulator(
        P, [0, 0, math.pi / 2, 0, 0, 0], GaussMarkovCurrent(mean_speed=0.5, sigma=0.0)
    )
    sim.step((0.0, 0.0), 0.01)
    assert sim.last_disturbance == pytest.approx([0.0, -P.d22 * 0.5, 0.0], abs=1e-12)
    # drifting with the current, the vehicle tends to the current's velocity
    sim = PlantSimulator(P, [0, 0, 0, 0, 0, 0], GaussMarkovCurrent(mean_speed=0.5, sigma=0.0))
    for _ in range(6000):
        sim.step((0.0, 0.0), 0.01)
    assert sim.state[3] == pytest.approx(0.5, abs=1e-3)


def test_gauss_markov_is_seeded_and_has_its_statistics():
    a, b = GaussMarkovCurrent(seed=3), GaussMarkovCurrent(seed=3)
    t = np.arange(0.0, 2000.0, 0.1)
    ca, cb = a.sample(t)[1], b.sample(t)[1]
    assert np.array_equal(ca, cb)
    speed = ca[:, 0]
    assert abs(speed.mean() - 0.5) < 0.05
    assert speed.std() == pytest.approx(0.1, rel=0.3)
    assert not np.array_equal(ca, GaussMarkovCurrent(seed=4).sample(t)[1])
    # asking in pieces gives the same process as asking at once
    c = GaussMarkovCurrent(seed=3)
    pieces = np.concatenate([c.sample(t[:5000])[1], c.sample(t[5000:])[1]])
    assert np.array_equal(pieces, ca)


def test_steady_turn_is_an_equilibrium_on_a_circle():
    """Constant (u, r): sway v = -m11 u r / d22, tau from (2a), (2c); the path is a circle."""
    u, r = 3.0, 0.1
    v = -P.m11 * u * r / P.d22
    tau = (P.d11 * u - P.m22 * v * r, P.d33 * r - (P.m11 - P.m22) * u * v)
    sim = PlantSimulator(P, [0.0, 0.0, 0.0, u, v, r], NoDisturbance())
    for _ in range(3000):
        sim.step(tau, 0.01)
    x, y, psi, u1, v1, r1 = sim.state
    assert (u1, v1, r1) == pytest.approx((u, v, r), abs=1e-9)
    # circle of radius U / r about the turning centre
    speed = math.hypot(u, v)
    course0 = math.atan2(v, u)
    cx, cy = -speed / r * math.sin(course0), speed / r * math.cos(course0)
    assert math.hypot(x - cx, y - cy) == pytest.approx(speed / r, abs=1e-6)
    assert psi == pytest.approx(r * 30.0, abs=1e-9)


def test_corrected_output_dynamics_match_finite_differences():
    """eta1'' = R (F + G tau + D) (eq. (9), errata) against the plant's own motion."""
    l = 0.12
    rng = np.random.default_rng(0)
    for _ in range(20):
        s = rng.normal(size=6) * [10, 10, 1, 3, 1, 0.5]
        tau = rng.normal(size=2) * [300, 100]
        d = rng.normal(size=3) * [10, 5, 2]
        h = 1e-4

        def traj(dt, s=s, tau=tau, d=d):
            # integrate exactly enough (RK4, tiny steps) for second differences
            x = s.copy()
            n = 20
            for _ in range(n):
                k1 = state_derivative(x, tau, d, P)
                k2 = state_derivative(x + dt / n / 2 * k1, tau, d, P)
                k3 = state_derivative(x + dt / n / 2 * k2, tau, d, P)
                k4 = state_derivative(x + dt / n * k3, tau, d, P)
                x = x + dt / n / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            return x

        ep, e0, em = (hand_position(traj(k * h), l) for k in (1, 0, -1))
        fd2 = (ep - 2 * e0 + em) / h**2
        fd1 = (ep - em) / (2 * h)
        assert fd1 == pytest.approx(hand_velocity(s, l), rel=1e-6, abs=1e-6)
        assert fd2 == pytest.approx(hand_acceleration(s, tau, d, P, l), rel=1e-4, abs=1e-4)


def test_divergence_is_reported_with_time_and_state():
    sim = PlantSimulator(P, [0, 0, 0, 0, 0, 0])
    with pytest.raises(SimulationDiverged, match=r"speed beyond 100.0 m/s.*t=0\.0000") as exc:
        sim.step((1e7, 0.0), 0.01)
    assert exc.value.state is not None and exc.value.t == pytest.approx(0.01)
    with pytest.raises(ValueError, match="non-finite tau"):
        PlantSimulator(P, [0] * 6).step((math.nan, 0.0), 0.01)
    with pytest.raises(ValueError, match="multiple of dt"):
        PlantSimulator(P, [0] * 6).step((0.0, 0.0), 0.0105)


def test_parameters_validated():
    with pytest.raises(ValueError, match="m11"):
        Hull(m11=0.0)
    with pytest.raises(ValueError, match="initial_state"):
        PlantSimulator(P, [0, 0, math.nan, 0, 0, 0])
