"""A seeded model of the controller-to-actuator network link (``mu`` in, the command applied out).

The paper's point is a command link that quantizes to save bandwidth; a real acoustic or radio
link also loses, delays, duplicates and reorders packets. This model sits in the actuator
channel's receive path (after the real DDS hop in the node graph, before the quantizer in
``auv-ftc sim`` and in campaigns) and decides, per control sample ``k``, which command the channel
applies. Everything is counted in control samples, so a lock-step SIL run and the offline loop
with the same seed make the same decisions sample for sample.

Per message (the command of sample ``k``, stamped ``k``), in this order, one row of five uniform
draws ``(loss, state, jitter, duplicate, reorder)`` from ``numpy.random.default_rng(seed)`` in
blocks of :data:`DRAW_BLOCK` rows (every draw is made whatever the parameters, so changing one
parameter never shifts the others' streams):

1. loss: Bernoulli with ``loss``; or, with ``burst.enabled``, Gilbert-Elliott: the state (good at
   the start) first moves good -> bad with ``burst.p_good_bad`` or bad -> good with
   ``burst.p_bad_good``, then the message is lost with ``burst.loss_good`` / ``burst.loss_bad``;
2. delay: ``ceil(delay / Ts)`` samples plus ``ceil(U jitter / Ts)``, ``U`` uniform in [0, 1):
   delays are rounded up to whole control periods (a command can only act at a sample);
3. duplicate: with ``duplicate``, a copy arrives one sample after the original;
4. reorder: with ``reorder``, the message is held back two more samples, behind its successor.

Receive at sample ``k``: of the copies arriving at ``k`` the newest stamp wins; it is applied if it
is newer than the last applied command (``delivered``), else dropped (``late``; a stale copy of a
duplicate is dropped silently). A copy superseded in the same sample counts as late too. When no
new command arrives the ``policy`` decides: ``hold`` the last applied command (zero before the
first), apply ``zero``, or ``failsafe``: hold, and after ``failsafe_samples`` consecutive samples
without a new command apply the channel's ``failsafe.tau`` until one arrives.

Statistics (cumulative): ``sent``, ``delivered``, ``lost``, ``late``, ``duplicated``; and the age of
the applied command, ``k - stamp`` samples. ``sent = delivered + lost + late + in flight``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from auv_ftc_ros.core.ops import SCALAR, Ops
from auv_msgs_py.params import check_fields, param

LINK_POLICIES = ("hold", "zero", "failsafe")
DRAW_BLOCK = 256  # rows of draws per refill (a constant of the stream: scalar and batch share it)
DRAWS = 5  # loss, state, jitter, duplicate, reorder
REORDER_SAMPLES = 2  # a reordered message arrives this many samples later, behind its successor
GRID_EPS = 1e-9  # delay / Ts on a float grid: 0.03 / 0.01 must be 3 samples, not 4


@dataclass(frozen=True)
class BurstSpec:
    """Gilbert-Elliott burst loss: a two-state Markov chain with a loss probability per state."""

    enabled: bool = param(False, "Gilbert-Elliott burst loss instead of link.loss")
    p_good_bad: float = param(0.01, "per-command probability good -> bad", lo=0.0, hi=1.0)
    p_bad_good: float = param(0.3, "per-command probability bad -> good", lo=0.0, hi=1.0)
    loss_good: float = param(0.0, "loss probability in the good state", lo=0.0, hi=1.0)
    loss_bad: float = param(1.0, "loss probability in the bad state", lo=0.0, hi=1.0)

    def __post_init__(self) -> None:
        check_fields(self, "link.burst.")


@dataclass(frozen=True)
class LinkSpec:
    """The link's parameters (``actuator_channel.link.*``); the defaults are an ideal wire."""

    loss: float = param(
        0.0,
        "Bernoulli loss probability per command (docs/link.md); unused with burst.enabled",
        lo=0.0,
        hi=1.0,
    )
    delay: float = param(
        0.0, "fixed delay, rounded up to whole control periods", unit="s", lo=0.0, hi=10.0
    )
    jitter: float = param(
        0.0,
        "extra delay uniform in [0, jitter), rounded up to whole control periods",
        unit="s",
        lo=0.0,
        hi=10.0,
    )
    duplicate: float = param(
        0.0, "probability that a command arrives twice (one sample apart)", lo=0.0, hi=1.0
    )
    reorder: float = param(
        0.0, "probability that a command arrives behind its successor", lo=0.0, hi=1.0
    )
    policy: str = param(
        "hold",
        "no new command at a sample: hold | zero | failsafe (after failsafe_samples)",
        choices=LINK_POLICIES,
    )
    failsafe_samples: int = param(
        10,
        "consecutive samples without a command before failsafe.tau (policy failsafe)",
        lo=1,
        hi=100000,
    )
    seed: int = param(0, "seed of the link's random stream", lo=0, hi=2**31 - 1, read_only=True)
    burst: BurstSpec = field(default_factory=BurstSpec)

    def __post_init__(self) -> None:
        check_fields(self, "link.")

    @property
    def ideal(self) -> bool:
        """No loss, delay, duplication or reordering: every command applies at its own sample."""
        b = self.burst
        lossless = (b.loss_good == b.loss_bad == 0.0) if b.enabled else (self.loss == 0.0)
        return lossless and self.delay == self.jitter == self.duplicate == self.reorder == 0.0


def delay_samples(seconds: Any, control_period: float, ops: Ops = SCALAR) -> Any:
    """``seconds`` as whole control periods, rounded up (``0.03 / 0.01`` is 3)."""
    return ops.maximum(0, ops.ceil(seconds / control_period - GRID_EPS))


def max_delay_samples(spec: LinkSpec, control_period: float) -> int:
    """The longest a copy can be in flight (samples): delay, jitter, reorder and duplicate."""
    return int(
        delay_samples(spec.delay, control_period)
        + delay_samples(spec.jitter, control_period)
        + REORDER_SAMPLES
        + 1
    )


def ideal_record(k: int) -> tuple[float, float, float, float, float, float]:
    """The run record's link fields (``LINK_FIELDS``) after sample ``k`` on an ideal wire,
    where the loops skip the model: age 0, every command sent and delivered, nothing else.
    """
    return (0.0, k + 1.0, k + 1.0, 0.0, 0.0, 0.0)


class LinkOutput(NamedTuple):
    """The receive side's decision at one sample (floats, or arrays over a batch's runs)."""

    mu: tuple[Any, Any]  # the command to run through the chain (unless failsafe)
    failsafe: Any  # apply the channel's failsafe.tau instead
    age: Any  # samples since the applied (held) command was sent; k + 1 before the first


class LinkStats(NamedTuple):
    """Cumulative counts (ints, or arrays over a batch's runs)."""

    sent: Any
    delivered: Any
    lost: Any
    late: Any
    duplicated: Any


class LinkLaw:
    """The link's decisions (see the module docstring), written once for one run (floats,
    :data:`SCALAR`) and for a batch of runs (arrays; ``spec``'s fields hold the runs' values).

    What differs between the two is below the law: where the draws come from (:meth:`_draws`)
    and where the messages in flight wait (:meth:`_put`, :meth:`_take`): a dict for one run, whose
    delays may change live; a ring per run for a batch (:mod:`auv_ftc_ros.core.batch.link`).
    """

    ops: Ops
    spec: LinkSpec
    control_period: float

    def _fill(self, value: float | int) -> Any:
        """A state's initial value (one run: ``value``; a batch: one per run)."""
        raise NotImplementedError

    def _draws(self) -> tuple[Any, Any, Any, Any, Any]:
        """The next row of draws ``(loss, state, jitter, duplicate, reorder)``."""
        raise NotImplementedError

    def _put(self, send: Any, arrival: Any, stamp: int, mu: tuple[Any, Any], copy: bool) -> None:
        """Where ``send`` holds, the message ``stamp`` waits for sample ``arrival``; one it
        supersedes there (not a copy) counts as ``late``.
        """
        raise NotImplementedError

    def _take(self, k: int) -> tuple[Any, Any, tuple[Any, Any], Any]:
        """``(have, stamp, mu, copy)`` of the message arriving at ``k`` (removed); older ones
        are forgotten (samples a node graph skipped).
        """
        raise NotImplementedError

    def reset_state(self) -> None:
        """No message in flight, nothing applied, the Gilbert-Elliott chain in its good state."""
        fill = self._fill
        self.bad = fill(False)
        self.last_stamp = fill(-1)
        self.last_mu = (fill(0.0), fill(0.0))
        self.missing = fill(0)
        self.sent, self.delivered, self.lost = fill(0), fill(0), fill(0)
        self.late, self.duplicated = fill(0), fill(0)

    @property
    def stats(self) -> LinkStats:
        """The cumulative counts."""
        return LinkStats(self.sent, self.delivered, self.lost, self.late, self.duplicated)

    def transfer(self, k: int, mu: tuple[Any, Any]) -> LinkOutput:
        """Send the command of sample ``k`` and decide what the channel applies at ``k``."""
        ops, s, ts = self.ops, self.spec, self.control_period
        b = s.burst
        r_loss, r_state, r_jitter, r_dup, r_reorder = self._draws()
        self.sent += 1
        moved = ops.where(self.bad, r_state >= b.p_bad_good, r_state < b.p_good_bad)
        self.bad = ops.where(b.enabled, moved, self.bad)
        p_loss = ops.where(b.enabled, ops.where(self.bad, b.loss_bad, b.loss_good), s.loss)
        sent = r_loss >= p_loss
        self.lost += ops.logical_not(sent)
        d = delay_samples(s.delay, ts, ops) + delay_samples(r_jitter * s.jitter, ts, ops)
        d = d + ops.where(r_reorder < s.reorder, REORDER_SAMPLES, 0)
        self._put(sent, k + d, k, mu, False)
        dup = sent & (r_dup < s.duplicate)
        self.duplicated += dup
        self._put(dup, k + d + 1, k, mu, True)
        have, stamp, got, copy = self._take(k)
        fresh = have & (stamp > self.last_stamp)
        # a stale original is late; a stale copy of a duplicate is dropped silently
        self.late += have & ops.logical_not(fresh | copy)
        self.delivered += fresh
        self.last_stamp = ops.where(fresh, stamp, self.last_stamp)
        last_u = ops.where(fresh, got[0], self.last_mu[0])
        last_r = ops.where(fresh, got[1], self.last_mu[1])
        self.last_mu = (last_u, last_r)
        self.missing = ops.where(fresh, 0, self.missing + 1)
        quiet = ops.logical_not(fresh)
        zero = quiet & (s.policy == "zero")
        failsafe = quiet & (s.policy == "failsafe") & (self.missing >= s.failsafe_samples)
        out = (ops.where(zero, 0.0, last_u), ops.where(zero, 0.0, last_r))
        return LinkOutput(out, failsafe, k - self.last_stamp)


class _Pending(NamedTuple):
    stamp: int
    mu: tuple[float, float]
    copy: bool


NOTHING = (False, -1, (0.0, 0.0), False)  # _take: no message arrives


class LinkModel(LinkLaw):
    """The link of one run (see the module docstring)."""

    ops = SCALAR

    def __init__(self, spec: LinkSpec, control_period: float) -> None:
        if not control_period > 0.0:
            raise ValueError(f"control_period must be > 0, got {control_period!r}")
        self.control_period = control_period
        self.spec = spec
        self.rng = np.random.default_rng(spec.seed)
        self._block = np.empty((0, DRAWS))
        self._row = 0
        self.reset_state()

    def reset_state(self) -> None:
        """No message in flight, nothing applied, the Gilbert-Elliott chain in its good state."""
        self._pending: dict[int, _Pending] = {}
        super().reset_state()

    def retune(self, spec: LinkSpec) -> None:
        """New parameters mid-run, keeping what is in flight and the random stream (the seed
        is fixed at construction).
        """
        self.spec = spec

    def _fill(self, value: float | int) -> Any:
        return value

    def _draws(self) -> tuple[float, float, float, float, float]:
        if self._row == len(self._block):
            self._block = self.rng.random((DRAW_BLOCK, DRAWS))
            self._row = 0
        r = self._block[self._row]
        self._row += 1
        return float(r[0]), float(r[1]), float(r[2]), float(r[3]), float(r[4])

    def _put(self, send: Any, arrival: Any, stamp: int, mu: tuple[Any, Any], copy: bool) -> None:
        if not send:
            return
        old = self._pending.get(arrival)
        if old is not None and not old.copy:
            self.late += 1  # superseded in its arrival sample by a newer command
        self._pending[arrival] = _Pending(stamp, mu, copy)

    def _take(self, k: int) -> tuple[Any, Any, tuple[Any, Any], Any]:
        pending = self._pending
        if len(pending) > 1 and min(pending) < k:  # samples skipped (node graph)
            for a in [a for a in pending if a < k]:
                del pending[a]
        got = pending.pop(k, None)
        return NOTHING if got is None else (True, got.stamp, got.mu, got.copy)
