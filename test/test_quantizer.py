import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_ftc_ros.core.ops import ARRAY, SCALAR, RowPerRun
from auv_ftc_ros.core.quantizer import (
    HysteresisQuantizer,
    IdentityQuantizer,
    LogarithmicQuantizer,
    UniformQuantizer,
    make_quantizer,
)

# u_min = 5, delta = 0.2: levels u_i = 5, 7.5, 11.25, ...; outputs {0, 5, 6, 7.5, 9, ...}
# thresholds: 0->5 above 5; 5->6 above 6.25; 6->7.5 above 7.5; 7.5->9 above 9.375;
#             9->7.5 at or below 7.5; 7.5->6 at or below 6.25; 6->5 at or below 5; 5->0 at 4.1667
HAND_SEQUENCE = [
    (0.0, 0.0),
    (4.5, 0.0),
    (5.1, 5.0),
    (6.0, 5.0),
    (6.3, 6.0),
    (7.0, 6.0),
    (7.6, 7.5),
    (9.0, 7.5),
    (9.4, 9.0),
    (8.0, 9.0),
    (7.49, 7.5),
    (6.5, 7.5),
    (6.24, 6.0),
    (5.5, 6.0),
    (4.99, 5.0),
    (4.5, 5.0),
    (4.1, 0.0),
    (3.0, 0.0),
    (-5.5, -5.0),
    (-7.6, -7.5),
    (-4.0, 0.0),
]


def test_hysteresis_hand_computed_sequence():
    q = HysteresisQuantizer(u_min=5.0, delta=0.2)
    got = [q.quantize(mu) for mu, _ in HAND_SEQUENCE]
    assert got == pytest.approx([expected for _, expected in HAND_SEQUENCE])
    changes = sum(1 for a, b in zip([0.0, *got], got, strict=False) if a != b)
    assert q.switches == changes


def test_hysteresis_jump_lands_on_the_level_of_eq15():
    # rising into (u_i/(1-delta), u_(i+1)] gives u_i (1+delta); into (u_i, u_i/(1-delta)] gives u_i
    q = HysteresisQuantizer(u_min=5.0, delta=0.2)
    u8 = 5.0 * 1.5**7  # 85.43
    assert q.quantize(100.0) == pytest.approx(u8)  # 100 in (u8, u8/0.8]
    q.reset()
    assert q.quantize(110.0) == pytest.approx(u8 * 1.2)  # 110 in (u8/0.8, u9]
    # falling from there: stays while |mu| > u8, then u8
    assert q.quantize(90.0) == pytest.approx(u8 * 1.2)
    assert q.quantize(85.0) == pytest.approx(u8)


def test_hysteresis_levels_and_density():
    q = HysteresisQuantizer(u_min=5.0, delta=0.2, levels=50)
    assert q.rho == pytest.approx(2.0 / 3.0)
    assert [q.level(i) for i in (1, 2, 3, 4)] == pytest.approx([5.0, 7.5, 11.25, 16.875])
    # identities of the errata: u_i (1+delta)/(1-delta) = u_(i+1)
    assert q.level(3) * 1.2 / 0.8 == pytest.approx(q.level(4))


def test_hysteresis_saturates_at_top_level():
    q = HysteresisQuantizer(u_min=1.0, delta=0.5, levels=3)
    top = q.level(3) * 1.5
    assert q.quantize(1e9) == pytest.approx(top)
    assert q.quantize(-1e9) == pytest.approx(-top)


@settings(max_examples=300, deadline=None)
@given(
    mus=st.lists(st.floats(-5e3, 5e3, allow_nan=False), min_size=1, max_size=200),
    delta=st.floats(0.01, 0.95),
    u_min=st.floats(0.1, 50.0),
)
def test_hysteresis_sector_bounds(mus, delta, u_min):
    """Q(mu) = G mu + lambda with 1 - delta <= G <= 1 + delta and |lambda| <= u_min (eq. (16))."""
    q = HysteresisQuantizer(u_min=u_min, delta=delta)
    levels = [u_min * q.rho ** (1 - i) for i in range(1, 51)]
    allowed = {0.0} | set(levels) | {u * (1 + delta) for u in levels}
    for mu in mus:
        out = q.quantize(mu)
        if abs(mu) > levels[-1]:  # beyond the top level the output saturates
            continue
        assert min(abs(abs(out) - a) for a in allowed) <= 1e-9 * max(1.0, abs(out))
        if out == 0.0:
            assert abs(mu) <= u_min * (1 + 1e-12)  # lambda = -mu, G = 1
        else:
            assert math.copysign(1.0, out) == math.copysign(1.0, mu)
            g = out / mu
            assert 1 - delta - 1e-12 <= g <= 1 + delta + 1e-12


@settings(max_examples=200, deadline=None)
@given(mu=st.floats(-1e4, 1e4, allow_nan=False), delta=st.floats(0.01, 0.95))
def test_logarithmic_sector_bounds(mu, delta):
    q = LogarithmicQuantizer(u_min=5.0, delta=delta)
    out = q.quantize(mu)
    if abs(mu) > 5.0 * q.rho**-49 / (1 - delta):  # beyond the top level the output saturates
        return
    if out == 0.0:
        assert abs(mu) <= 5.0 / (1 + delta) * (1 + 1e-12)
    else:
        assert 1 - delta - 1e-9 <= out / mu <= 1 + delta + 1e-9


def test_hysteresis_switches_far_less_than_static_on_noisy_input():
    """The point of the hysteresis quantizer: less chattering near a threshold."""
    rng = np.random.default_rng(1)
    mu = 7.5 / 0.8 + 0.2 * rng.standard_normal(5000)  # sitting on the 7.5 -> 9 threshold
    hyst, log = HysteresisQuantizer(), LogarithmicQuantizer()
    for m in mu:
        hyst.quantize(float(m))
        log.quantize(float(m))
    assert hyst.switches * 5 < log.switches


def test_static_quantizers():
    assert UniformQuantizer(step=2.0).quantize(3.1) == 4.0
    assert UniformQuantizer(step=2.0).quantize(-2.9) == -2.0
    assert IdentityQuantizer().quantize(1.23) == 1.23
    assert LogarithmicQuantizer(u_min=5.0, delta=0.2).quantize(8.0) == pytest.approx(7.5)


@pytest.mark.parametrize("kind", ["hysteresis", "logarithmic", "uniform", "none"])
def test_non_finite_input_refused(kind):
    q = make_quantizer(kind)
    with pytest.raises(ValueError, match="non-finite"):
        q.quantize(math.nan)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"delta": 1.0}, "delta"), ({"delta": 0.0}, "delta"), ({"u_min": -1.0}, "u_min")],
)
def test_bad_parameters_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        HysteresisQuantizer(**kwargs)
    with pytest.raises(ValueError, match="unknown quantizer"):
        make_quantizer("fancy")


def test_the_relay_move_is_the_same_for_one_run_and_for_a_batch():
    """``Ops.relay``: one threshold at a time for one run, a sorted search for a batch (one
    table for every run, or a row per run): the same state from every state and input.
    """
    rng = np.random.default_rng(20261217)
    qs = [
        HysteresisQuantizer(u_min=u, delta=d, levels=12)
        for u, d in ((5.0, 0.2), (2.0, 0.4), (9.0, 0.05))
    ]
    n = 4000
    k = rng.integers(0, 25, n)
    a = np.exp(rng.uniform(-1.0, 6.0, n))
    a[:50] = [q.up_thresholds[i % 24] for q in qs for i in range(17)][:50]  # on a threshold
    which = rng.integers(0, len(qs), n)
    want = np.array(
        [
            SCALAR.relay(int(k[i]), float(a[i]), qs[w].up_thresholds, qs[w].down_thresholds)
            for i, w in enumerate(which)
        ]
    )
    per_run = ARRAY.relay(
        k,
        a,
        RowPerRun(np.array([qs[w].up_thresholds for w in which])),
        RowPerRun(np.array([qs[w].down_thresholds for w in which])),
    )
    assert np.array_equal(per_run, want)
    for j, q in enumerate(qs):
        mine = which == j
        shared = ARRAY.relay(
            k[mine], a[mine], np.array(q.up_thresholds), np.array(q.down_thresholds)
        )
        assert np.array_equal(shared, want[mine])
    assert len(set(want - k)) > 3  # moves up, down and none were all exercised
