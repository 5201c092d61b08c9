import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from auv_ftc_ros.core.actuator_chain import ActuatorAxis, ActuatorChain
from auv_ftc_ros.core.dead_zone import DeadZone
from auv_ftc_ros.core.faults import ChannelFault, FaultSpec
from auv_ftc_ros.core.quantizer import IdentityQuantizer


def test_dead_zone_eq11_values():
    h = DeadZone(a_right=1.2, a_left=1.2, b_right=10.0, b_left=-5.0)
    assert h(20.0) == pytest.approx(12.0)
    assert h(10.0) == 0.0
    assert h(0.0) == 0.0
    assert h(-5.0) == 0.0
    assert h(-15.0) == pytest.approx(-12.0)
    asym = DeadZone(a_right=2.0, a_left=0.5, b_right=1.0, b_left=-1.0)
    assert asym(3.0) == pytest.approx(4.0)
    assert asym(-3.0) == pytest.approx(-1.0)


@given(j=st.floats(-1e4, 1e4, allow_nan=False))
def test_dead_zone_decomposition_eq12_14(j):
    h = DeadZone()
    a, lam = h.decomposition(j)
    assert a * j + lam == pytest.approx(h(j), abs=1e-9)
    assert abs(lam) <= h.l_bound() + 1e-9  # (14)


def test_dead_zone_validation():
    with pytest.raises(ValueError, match="b_P <= b_A"):
        DeadZone(b_right=-1.0, b_left=1.0)
    with pytest.raises(ValueError, match="slopes"):
        DeadZone(a_right=0.0)


def test_fault_identity_eq10_and_schedule():
    f = ChannelFault(FaultSpec(enabled=True, loe=0.7, bias=30.0, start=40.0))
    assert f.apply(39.99, 100.0)[0] == 100.0
    tau, st_ = f.apply(40.0, 100.0)
    assert tau == pytest.approx(0.7 * 100.0 + 30.0)
    assert (st_.gamma, st_.chi) == pytest.approx((0.7, 30.0))


def test_fault_ramp_and_intermittent():
    ramp = ChannelFault(
        FaultSpec(enabled=True, loe=0.5, bias=10.0, start=1.0, profile="ramp", ramp_duration=2.0)
    )
    tau, _ = ramp.apply(2.0, 100.0)  # halfway: gamma 0.75, chi 5
    assert tau == pytest.approx(0.75 * 100.0 + 5.0)
    inter = ChannelFault(
        FaultSpec(enabled=True, loe=0.5, start=0.0, profile="intermittent", period=10.0, duty=0.3)
    )
    assert inter.apply(1.0, 10.0)[0] == pytest.approx(5.0)
    assert inter.apply(5.0, 10.0)[0] == pytest.approx(10.0)
    assert inter.apply(12.0, 10.0)[0] == pytest.approx(5.0)


def test_lock_in_place_hold_and_value():
    hold = ChannelFault(FaultSpec(enabled=True, lock=True, start=1.0))
    assert hold.apply(0.5, 5.0)[0] == 5.0
    assert hold.apply(1.0, 7.0)[0] == 7.0  # engages, captures 7
    assert hold.apply(2.0, -50.0)[0] == 7.0
    fixed = ChannelFault(
        FaultSpec(enabled=True, lock=True, lock_hold=False, lock_value=3.0, loe=0.5)
    )
    assert fixed.apply(0.0, 100.0)[0] == pytest.approx(1.5)  # LOE still acts on the locked value


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"loe": 0.0}, "loe"),
        ({"loe": 1.5}, "loe"),
        ({"bias": math.inf}, "bias"),
        ({"profile": "wobble"}, "profile"),
        ({"duty": 0.0}, "duty"),
    ],
)
def test_fault_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FaultSpec(**kwargs)


def test_chain_composition_and_safety():
    ch = ActuatorAxis(IdentityQuantizer(), DeadZone(1.2, 1.2, 10.0, -5.0), tau_max=100.0)
    chain = ActuatorChain((ch, ActuatorAxis(IdentityQuantizer())))
    chain.set_fault("u", FaultSpec(enabled=True, loe=0.5, bias=2.0))
    out = chain.apply(0.0, (60.0, 20.0))
    assert out.dead_zone[0] == pytest.approx(1.2 * 50.0)
    assert out.tau[0] == pytest.approx(0.5 * 60.0 + 2.0)
    assert chain.apply(0.0, (1e6, 0.0)).dead_zone[0] == pytest.approx(100.0)  # saturation
    with pytest.raises(ValueError, match="non-finite"):
        chain.apply(0.0, (math.nan, 0.0))
    with pytest.raises(ValueError, match="non-finite"):
        chain.apply(0.0, (0.0, math.inf))
