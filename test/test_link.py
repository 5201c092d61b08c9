"""The command link model (core/link.py, docs/link.md): its statistics against closed forms, its
decisions sample by sample, the batch model equal to the single-run one, and the closed loop
with an impaired link.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from auv_ftc_ros.apps.campaign.batch_engine import run_metrics, simulate_scenarios
from auv_ftc_ros.builders.offline import configure, run_offline
from auv_ftc_ros.builders.scenario import Scenario
from auv_ftc_ros.core.batch.link import BatchLink
from auv_ftc_ros.core.link import BurstSpec, LinkModel, LinkSpec
from auv_msgs_py.params import ScenarioError

TS = 0.01
N = 100_000


def run_link(spec: LinkSpec, n: int = N) -> tuple[LinkModel, list[bool]]:
    """Send ``n`` commands (``mu = (k, -k)``); which of them were lost."""
    link = LinkModel(spec, TS)
    lost = []
    for k in range(n):
        before = link.lost
        link.transfer(k, (float(k), -float(k)))
        lost.append(link.lost > before)
    return link, lost


def test_bernoulli_loss_rate_within_four_standard_errors():
    link, lost = run_link(LinkSpec(loss=0.1, seed=3))
    se = math.sqrt(0.1 * 0.9 / N)
    assert abs(np.mean(lost) - 0.1) <= 4 * se
    assert link.sent == N and link.delivered + link.lost == N


def _ge_loss_rate_and_se(b: BurstSpec, n: int) -> tuple[float, float]:
    """Closed forms of the Gilbert-Elliott chain (state moves first, then the loss draw):
    stationary ``pi_bad = p_gb / (p_gb + p_bg)``, loss rate ``pi . l``, and the standard error of
    the mean of ``n`` correlated loss indicators, ``sqrt((p (1 - p) + 2 l' D_pi (Z - I) l) / n)``
    with the fundamental matrix ``Z = (I - P + 1 pi')^-1`` (Kemeny and Snell).
    """
    p_mat = np.array([[1 - b.p_good_bad, b.p_good_bad], [b.p_bad_good, 1 - b.p_bad_good]])
    pi = np.array([b.p_bad_good, b.p_good_bad]) / (b.p_good_bad + b.p_bad_good)
    lv = np.array([b.loss_good, b.loss_bad])
    p = float(pi @ lv)
    z = np.linalg.inv(np.eye(2) - p_mat + np.outer(np.ones(2), pi))
    var = p * (1 - p) + 2 * float(lv @ np.diag(pi) @ (z - np.eye(2)) @ lv)
    return p, math.sqrt(var / n)


def test_gilbert_elliott_loss_rate_against_the_closed_form():
    burst = BurstSpec(enabled=True, p_good_bad=0.02, p_bad_good=0.25, loss_good=0.01, loss_bad=0.7)
    _, lost = run_link(LinkSpec(burst=burst, seed=11))
    rate, se = _ge_loss_rate_and_se(burst, N)
    assert abs(np.mean(lost) - rate) <= 4 * se, (np.mean(lost), rate, se)


def test_gilbert_burst_length_against_the_closed_form():
    """Gilbert's case (no loss when good, all lost when bad): a burst is a stay in the bad
    state, geometric with mean ``1 / p_bg`` and variance ``(1 - p_bg) / p_bg^2``, independent
    from burst to burst; the stationary loss rate ``p_gb / (p_gb + p_bg)``.
    """
    burst = BurstSpec(enabled=True, p_good_bad=0.01, p_bad_good=0.2, loss_good=0.0, loss_bad=1.0)
    _, lost = run_link(LinkSpec(burst=burst, seed=5))
    x = np.asarray(lost, dtype=int)
    edges = np.diff(np.concatenate([[0], x, [0]]))
    lengths = np.nonzero(edges == -1)[0] - np.nonzero(edges == 1)[0]
    q = burst.p_bad_good
    se = math.sqrt((1 - q) / q**2 / len(lengths))
    assert len(lengths) > 500
    assert abs(lengths.mean() - 1 / q) <= 4 * se, (lengths.mean(), 1 / q, se)
    rate, se_rate = _ge_loss_rate_and_se(burst, N)
    assert abs(x.mean() - rate) <= 4 * se_rate


def test_a_delay_is_whole_samples_rounded_up_and_hold_before_the_first():
    link = LinkModel(LinkSpec(delay=0.025), TS)  # 2.5 periods -> 3
    got = [link.transfer(k, (float(k), 0.0)) for k in range(10)]
    assert [g.mu[0] for g in got[:3]] == [0.0, 0.0, 0.0]  # nothing yet: zero held
    assert [g.mu[0] for g in got[3:]] == [float(k - 3) for k in range(3, 10)]
    assert [g.age for g in got[3:]] == [3] * 7 and got[0].age == 1
    exact = LinkModel(LinkSpec(delay=0.03), TS)
    assert [exact.transfer(k, (float(k), 0.0)).mu[0] for k in range(5)][3:] == [0.0, 1.0]


def test_policies_when_no_command_arrives():
    lose_all = dict(loss=1.0)
    hold = LinkModel(LinkSpec(loss=0.5, seed=1), TS)
    outs = [hold.transfer(k, (float(k), 1.0)) for k in range(50)]
    assert all(o.mu[0] <= k for k, o in enumerate(outs)) and not any(o.failsafe for o in outs)
    zero = LinkModel(LinkSpec(policy="zero", **lose_all), TS)
    assert zero.transfer(0, (5.0, 5.0)).mu == (0.0, 0.0)
    ok = LinkModel(LinkSpec(policy="failsafe", failsafe_samples=3), TS)
    assert ok.transfer(0, (5.0, 6.0)) == ((5.0, 6.0), False, 0)
    fs = LinkModel(LinkSpec(policy="failsafe", failsafe_samples=3, **lose_all), TS)
    flags = [fs.transfer(k, (1.0, 1.0)).failsafe for k in range(5)]
    assert flags == [False, False, True, True, True]


def test_accounting_holds_with_every_impairment():
    spec = LinkSpec(loss=0.1, delay=0.02, jitter=0.03, duplicate=0.2, reorder=0.2, seed=8)
    link = LinkModel(spec, TS)
    applied = []
    for k in range(20_000):
        out = link.transfer(k, (float(k), 0.0))
        applied.append(out.mu[0])
    in_flight = sum(1 for p in link._pending.values() if not p.copy)
    assert link.sent == link.delivered + link.lost + link.late + in_flight
    assert link.late > 0 and link.duplicated > 0
    # the applied command never goes back in time: a stale copy is never applied
    assert all(b >= a for a, b in itertools.pairwise(applied))


def test_parameters_are_refused_with_their_names():
    bad = [
        (lambda: LinkSpec(loss=1.5), r"link\.loss must be in \[0.0, 1.0\], got 1.5"),
        (lambda: LinkSpec(delay=-1.0), "link.delay"),
        (lambda: LinkSpec(jitter=math.nan), "link.jitter"),
        (lambda: LinkSpec(policy="drop"), "link.policy must be one of"),
        (lambda: LinkSpec(failsafe_samples=0), "link.failsafe_samples"),
        (lambda: BurstSpec(p_bad_good=2.0), "link.burst.p_bad_good"),
    ]
    for build, match in bad:
        with pytest.raises(ValueError, match=match):
            build()
    with pytest.raises(ScenarioError, match=r"actuator_channel\.link\.loss"):
        run_offline(
            configure(Scenario.load("paper"), None, None, 1.0, ["actuator_channel.link.loss=1.5"])
        )


def test_batch_link_equals_the_single_run_model():
    specs = [
        LinkSpec(loss=0.2, delay=0.03, jitter=0.02, duplicate=0.1, reorder=0.1, seed=5),
        LinkSpec(
            burst=BurstSpec(enabled=True, p_good_bad=0.05, p_bad_good=0.3),
            policy="failsafe",
            failsafe_samples=3,
            seed=9,
        ),
        LinkSpec(loss=0.3, policy="zero", seed=2),
        LinkSpec(),
    ]
    singles = [LinkModel(s, TS) for s in specs]
    batch = BatchLink([LinkModel(s, TS) for s in specs])
    rng = np.random.default_rng(0)
    for k in range(3000):
        mu = rng.normal(size=(2, len(specs)))
        out = batch.transfer(k, (mu[0], mu[1]))
        for i, single in enumerate(singles):
            o = single.transfer(k, (float(mu[0, i]), float(mu[1, i])))
            assert (o.mu, o.failsafe, o.age) == (
                (float(out.mu[0][i]), float(out.mu[1][i])),
                bool(out.failsafe[i]),
                int(out.age[i]),
            ), (k, i)
    for i, single in enumerate(singles):
        assert tuple(single.stats) == tuple(int(s[i]) for s in batch.stats)


def test_impaired_link_in_the_closed_loop_batch_equals_single_run():
    sets = [
        [
            "actuator_channel.link.loss=0.2",
            "actuator_channel.link.delay=0.03",
            "actuator_channel.link.jitter=0.02",
            "actuator_channel.link.duplicate=0.1",
            "actuator_channel.link.reorder=0.1",
            "actuator_channel.link.seed=5",
        ],
        [
            "actuator_channel.link.burst.enabled=true",
            "actuator_channel.link.policy=failsafe",
            "actuator_channel.link.failsafe_samples=2",
            "actuator_channel.link.seed=9",
            "actuator_channel.failsafe.tau=[10.0, -5.0]",
        ],
        [],
    ]
    scns = [configure(Scenario.load("paper"), None, None, 10.0, s) for s in sets]
    batch = simulate_scenarios(scns, record=True)
    for i, scn in enumerate(scns):
        off = run_offline(scn)
        ser = batch.result.series[i]
        for key, arr in off.result.series.items():
            np.testing.assert_allclose(ser[key], arr, rtol=0, atol=1e-8, err_msg=key)
        bm, om = run_metrics(batch, i)["link"], off.metrics["link"]
        assert bm == pytest.approx(om, rel=1e-12)
    # the fail-safe policy did act, with the channel's failsafe.tau
    s = run_offline(scns[1]).result.series
    safe = (s["tau_u"] == 10.0) & (s["tau_r"] == -5.0) & (s["q_u"] == 0.0)
    assert safe.any()


def test_the_paper_scenario_through_a_lossy_delayed_link():
    """Issue 11: loss 10 %, delay 20 ms: no divergence, RMS <= 0.2 m, the loss rate as set."""
    m = run_offline(
        configure(
            Scenario.load("paper"),
            None,
            None,
            None,
            ["actuator_channel.link.loss=0.1", "actuator_channel.link.delay=0.02"],
        )
    ).metrics
    assert not m["diverged"] and m["rms_error_m"] <= 0.2
    link = m["link"]
    se = math.sqrt(0.1 * 0.9 / link["sent"])
    assert abs(link["lost"] / link["sent"] - 0.1) <= 4 * se
    assert link["age_max_s"] >= 0.02 and m["foreign_commands"] == 0
