"""The command path of a sample (core/command_path.py): link, then fail-safe or chain, written
once for `auv-ftc sim`, the actuator channel node and (in its batch form) campaigns.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from auv_ftc_ros.builders.offline import build_all, configure
from auv_ftc_ros.builders.scenario import Scenario, build_chain, build_command_path
from auv_ftc_ros.core.batch.command_path import BatchCommandPath
from auv_ftc_ros.core.command_path import CommandPath
from auv_ftc_ros.core.faults import FaultSpec
from auv_ftc_ros.core.link import LinkSpec, ideal_record
from auv_msgs_py import contract

CHAIN = "actuator_channel"


def _path(*sets: str, model: bool = True) -> CommandPath:
    scenario = configure(Scenario.load("paper"), overrides=list(sets))
    p = scenario.params(CHAIN)
    return build_command_path(p, scenario.control_period, model_ideal_link=model)


def _chain(*sets: str):
    return configure(Scenario.load("paper"), overrides=list(sets)).params(CHAIN)


def test_an_ideal_wire_records_what_the_ideal_model_records():
    wire, model = _path(model=False), _path(model=True)
    assert wire.wire and not model.wire
    for k in range(50):
        mu = (40.0 * np.sin(0.1 * k), 15.0 * np.cos(0.07 * k))
        (act_a, link_a, safe_a), (act_b, link_b, safe_b) = (
            wire.apply(k, k * 0.01, mu),
            model.apply(k, k * 0.01, mu),
        )
        assert act_a == act_b
        assert link_a == link_b == ideal_record(k)
        assert safe_a is safe_b is False


def test_the_link_policy_fails_safe_with_failsafe_tau():
    path = _path(
        f"{CHAIN}.link.loss=1.0",
        f"{CHAIN}.link.policy=failsafe",
        f"{CHAIN}.link.failsafe_samples=2",
        f"{CHAIN}.failsafe.tau=[3.0, -1.0]",
    )
    outs = [path.apply(k, k * 0.01, (50.0, 20.0)) for k in range(4)]
    # every command lost: the second sample without a new one is the second of failsafe_samples
    assert [safe for _, _, safe in outs] == [False, True, True, True]
    assert outs[3][0].tau == (3.0, -1.0)
    assert outs[0][0].tau == (0.0, 0.0)  # held: nothing applied yet, the chain's output of 0
    assert outs[3][1][3] == 4.0  # link_lost counts every command


def test_fail_safe_without_a_command_steps_neither_link_nor_chain():
    path = _path(f"{CHAIN}.failsafe.tau=[1.0, 2.0]")
    path.apply(0, 0.0, (100.0, 10.0))
    switches = dict(path.switches)
    act, link, safe = path.fail_safe(3)
    assert safe and act.tau == (1.0, 2.0)
    assert link[0] == pytest.approx(3 * 0.01)  # the held command's age: sample 0 at 3
    assert link[1] == 1.0  # one command sent, none for the fail-safe's sample
    assert path.switches == switches


def test_retune_keeps_the_relay_unless_the_quantizer_changed():
    path = _path()
    path.apply(0, 0.0, (30.0, 0.0))
    relay = path.chain.axes[0].quantizer
    state = dataclasses.asdict(relay)  # type: ignore[call-overload]
    path.retune(build_chain(_chain(f"{CHAIN}.dead_zone.b_right=[12.0, 10.0]")))
    assert path.chain.axes[0].quantizer is relay and dataclasses.asdict(relay) == state
    assert path.chain.axes[0].dead_zone.b_right == 12.0
    relay_r = path.chain.axes[1].quantizer
    path.retune(build_chain(_chain(f"{CHAIN}.quantizer.delta=[0.3, 0.2]")))  # u's delta only
    fresh = path.chain.axes[0].quantizer
    assert fresh is not relay and fresh.switches == 0 and fresh.delta == 0.3
    assert path.chain.axes[1].quantizer is relay_r  # the r axis: its parameters unchanged


def test_retune_keeps_a_lock_and_releases_it_when_the_lock_is_switched_off():
    on = (f"{CHAIN}.fault.u.enabled=true", f"{CHAIN}.fault.u.start=0")
    lock = (*on, f"{CHAIN}.fault.u.lock=true")
    path = _path(*lock)
    held = path.apply(0, 0.0, (60.0, 0.0))[0].tau[0]
    # another axis' parameter changes: u's lock keeps the value it captured
    path.retune(build_chain(_chain(*lock, f"{CHAIN}.dead_zone.b_right=[10.0, 12.0]")))
    assert path.apply(1, 0.01, (-60.0, 0.0))[0].tau[0] == held
    path.retune(build_chain(_chain(*on, f"{CHAIN}.fault.u.lock=false")))
    assert path.apply(2, 0.02, (-60.0, 0.0))[0].tau[0] != held


def test_a_wire_refuses_a_lossy_link_and_a_model_takes_it():
    wire, model = _path(model=False), _path(model=True)
    with pytest.raises(ValueError, match="wire_when_ideal"):
        wire.retune(link=LinkSpec(loss=0.5))
    wire.retune(link=LinkSpec())  # still ideal: nothing to refuse
    model.retune(link=LinkSpec(loss=0.5, seed=2))
    assert model.link.spec.loss == 0.5


def test_the_truth_row_is_the_contracts_layout_and_reads_back():
    path = _path(f"{CHAIN}.fault.u.enabled=true", f"{CHAIN}.fault.u.start=0")
    out = path.apply(0, 0.0, (50.0, 5.0))
    act = out[0]
    row = CommandPath.truth_row(0.0, out)
    assert len(row) == len(contract.FAULT_TRUTH_FIELDS)
    values = dict(zip(contract.FAULT_TRUTH_FIELDS, row, strict=True))
    assert values["gamma_u"] == act.faults[0].gamma and values["chi_r"] == 0.0
    faults, safe, link = contract.fault_truth_parts(values)
    assert (faults[0].gamma, faults[0].chi) == (act.faults[0].gamma, act.faults[0].chi)
    assert safe is False and link == tuple(out[1])


def test_a_chain_refuses_a_non_finite_command():
    with pytest.raises(ValueError, match="non-finite mu"):
        _path(model=False).apply(0, 0.0, (float("nan"), 0.0))


@pytest.mark.parametrize(
    "sets",
    [
        (),
        (f"{CHAIN}.link.loss=0.3", f"{CHAIN}.link.policy=failsafe", f"{CHAIN}.link.seed=7"),
        (f"{CHAIN}.link.delay=0.02", f"{CHAIN}.fault.r.enabled=true", f"{CHAIN}.fault.r.start=0.1"),
    ],
)
def test_the_batch_path_is_the_single_paths_sample_for_sample(sets):
    scenarios = [
        configure(Scenario.load("paper"), overrides=[*sets, f"{CHAIN}.failsafe.tau=[{i}.0, 1.0]"])
        for i in range(3)
    ]
    singles = [build_all(s).command for s in scenarios]
    batch = BatchCommandPath([build_all(s).command for s in scenarios], 0.01)
    alive = np.ones(3, dtype=bool)
    rng = np.random.default_rng(0)
    for k in range(60):
        mu = rng.normal(0.0, 40.0, (2, 3))
        got, got_link, got_safe = batch.apply(k, k * 0.01, (mu[0], mu[1]), alive)
        for i, single in enumerate(singles):
            want, want_link, want_safe = single.apply(k, k * 0.01, (mu[0, i], mu[1, i]))
            assert (got.tau[0][i], got.tau[1][i]) == want.tau
            assert (got.q[0][i], got.q[1][i]) == want.q
            assert [float(np.asarray(f)[i] if np.ndim(f) else f) for f in got_link] == list(
                want_link
            )
            assert bool(np.asarray(got_safe)[i] if np.ndim(got_safe) else got_safe) == want_safe
    assert (batch.switches == np.array([[s.switches[c] for s in singles] for c in "ur"])).all()


def test_a_chain_fault_set_live_acts_from_the_next_sample():
    path = _path()
    before = path.apply(0, 0.0, (100.0, 0.0))[0].tau[0]
    path.chain.set_fault("u", FaultSpec(enabled=True, start=0.0, loe=0.5))
    after = path.apply(1, 0.01, (100.0, 0.0))[0]
    assert after.tau[0] == pytest.approx(0.5 * after.dead_zone[0]) and before != after.tau[0]
