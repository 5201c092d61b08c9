"""Convergence and effort metrics of runs, computed from their time series alone (so the offline
simulator, the SIL graph, a recorded bag and a campaign's batch of runs all share this code).

:class:`MetricsAccumulator` is the one implementation: it takes blocks of samples for ``n`` runs at
once (arrays ``(samples, n)``), so a campaign's batch simulator feeds it as it goes and keeps no
time series, and :func:`compute_metrics` feeds it one run's whole series in one block.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_msgs_py.contract import LINK_FIELDS, NAV_SIGNALS
from auv_msgs_py.state import STATE_NAMES

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

TRANSIENT_END_S = 20.0  # start of the window of rms_error_m and the tau ranges
SETTLE_BAND_M = 1.0
COMMAND_SIGNALS = ("mu_u", "mu_r", "q_u", "q_r")  # MetricsAccumulator.update's ``command``
_EPS = 1e-9  # s: sample times are on a nanosecond grid; window edges are inclusive


def navigation_error(measured: Sequence[Any], truth: Sequence[Any]) -> FloatArray:
    """What the controller read minus the truth, per state quantity (``(6, ...)``; the heading's
    difference wrapped to [-pi, pi)).
    """
    diff = np.array([np.asarray(m, dtype=float) - t for m, t in zip(measured, truth, strict=True)])
    diff[2] = (diff[2] + math.pi) % (2.0 * math.pi) - math.pi
    return diff


def tracking_error(series: Mapping[str, FloatArray]) -> FloatArray:
    """``|eta1 - eta_d|`` per sample (m), eta1 the scored point of eq. (8)."""
    return np.hypot(series["x1"] - series["x_d"], series["y1"] - series["y_d"])


class MetricsAccumulator:
    """The metrics of ``n`` runs, fed block by block in sample order.

    Args:
        n: number of runs.
        fault_time: first fault time per run (s; ``inf`` or ``nan`` for a healthy run), shape
            ``(n,)`` or a scalar for all.
        window: ``(start, end)`` (s) of the convergence window, or ``None``.
        tol: the convergence tolerance (m): also gives the settle time into that band.
        actuators: the vehicle's actuators whose states :meth:`update` takes (none: ideal).

    """

    def __init__(
        self,
        n: int,
        fault_time: float | FloatArray = math.inf,
        window: tuple[float, float] | None = None,
        tol: float | None = None,
        actuators: Sequence[str] = (),
    ) -> None:
        self.n = n
        self.actuators = list(actuators)
        self.act_peak = np.zeros((len(self.actuators), n))  # peak |state rate| per actuator
        self.act_prev: tuple[float, FloatArray] | None = None  # the last sample's t and states
        # chatter over the late window: steps between consecutive samples, the later one late
        self.cmd_seen = False
        self.cmd_prev: tuple[float, FloatArray] | None = None  # the last sample's mu and q
        self.late_time = np.zeros(n)  # s spanned by those steps
        self.mu_tv = np.zeros((2, n))  # sum |mu_k - mu_k-1|
        self.mu_reversals = np.zeros((2, n))  # steps where mu changes sign
        self.late_steps = np.zeros(n)
        self.q_switches = np.zeros((2, n))
        self.act_travel = np.zeros((len(self.actuators), n))  # sum |state_k - state_k-1|
        ft = np.broadcast_to(np.asarray(fault_time, dtype=float), (n,)).copy()
        self.fault_time = np.where(np.isnan(ft), np.inf, ft)
        self.window, self.tol = window, tol
        self.times: list[FloatArray] = []  # the shared sample times, block by block
        self.samples = np.zeros(n, dtype=np.int64)  # valid samples per run
        self.pre = np.zeros(n, dtype=np.int64)  # samples before the fault
        self.last_out = np.full(n, -1, dtype=np.int64)  # last pre-fault sample outside 1 m
        self.last_out_tol = np.full(n, -1, dtype=np.int64)  # last sample outside tol
        self.late = np.zeros(n, dtype=np.int64)
        self.sumsq = np.zeros(n)
        self.post = np.zeros(n, dtype=np.int64)
        self.post_max = np.full(n, -np.inf)
        self.tau_min = np.full((2, n), np.inf)
        self.tau_max = np.full((2, n), -np.inf)
        self.peak_u = np.full(n, -np.inf)
        self.peak_r = np.full(n, -np.inf)
        self.win = np.zeros(n, dtype=np.int64)
        self.win_max = np.full(n, -np.inf)
        self.finite = np.ones(n, dtype=bool)
        self.link_seen = False
        self.age_sum = np.zeros(n)
        self.age_max = np.zeros(n)
        self.link_counts = np.zeros((len(LINK_FIELDS) - 1, n))  # the cumulative counters
        self.nav_sumsq = np.zeros((len(STATE_NAMES), n))  # sum (measured - truth)^2
        self.nav_samples = np.zeros(n, dtype=np.int64)  # the samples with a measurement

    def update(
        self,
        t: FloatArray,
        err: FloatArray,
        u: FloatArray,
        r: FloatArray,
        tau_u: FloatArray,
        tau_r: FloatArray,
        valid: BoolArray | None = None,
        finite: BoolArray | None = None,
        link: FloatArray | None = None,
        actuators: FloatArray | None = None,
        command: FloatArray | None = None,
        navigation: FloatArray | None = None,
    ) -> None:
        """One block: ``t`` shape ``(m,)``, the signals ``(m, n)``; ``valid`` marks the samples
        each run has (a diverged run has none after its divergence); ``finite`` (``(m, n)``)
        whether every recorded signal of that sample is finite (default: these signals);
        ``link`` the :data:`LINK_FIELDS` as ``(6, m, n)`` (age in s, then cumulative counts);
        ``actuators`` the actuators' states ``(k, m, n)`` (the constructor's order);
        ``command`` ``mu_u, mu_r, q_u, q_r`` as ``(4, m, n)`` (the chatter metrics);
        ``navigation`` the :func:`navigation_error` ``(6, m, n)`` of a run with a navigation
        model.
        """
        t = np.asarray(t, dtype=float)
        m = len(t)
        if m == 0:
            return
        base = sum(len(b) for b in self.times)
        self.times.append(t.copy())  # the caller may reuse its buffer
        if valid is None:
            valid = np.ones((m, self.n), dtype=bool)
        idx = base + np.arange(m)[:, None]
        tt = t[:, None]
        pre = valid & (tt < self.fault_time - _EPS)
        self.pre += pre.sum(axis=0)
        outside = pre & (err >= SETTLE_BAND_M)
        self.last_out = np.maximum(self.last_out, np.where(outside, idx, -1).max(axis=0))
        if self.tol is not None:
            out_tol = valid & (err > self.tol)
            self.last_out_tol = np.maximum(
                self.last_out_tol, np.where(out_tol, idx, -1).max(axis=0)
            )
        late = valid & (tt >= TRANSIENT_END_S - _EPS)
        self.late += late.sum(axis=0)
        self.sumsq += np.where(late, err * err, 0.0).sum(axis=0)
        for i, tau in enumerate((tau_u, tau_r)):
            self.tau_min[i] = np.minimum(self.tau_min[i], np.where(late, tau, np.inf).min(axis=0))
            self.tau_max[i] = np.maximum(self.tau_max[i], np.where(late, tau, -np.inf).max(axis=0))
        post = valid & (tt >= self.fault_time - _EPS)
        self.post += post.sum(axis=0)
        self.post_max = np.maximum(self.post_max, np.where(post, err, -np.inf).max(axis=0))
        self.peak_u = np.maximum(self.peak_u, np.where(valid, np.abs(u), -np.inf).max(axis=0))
        self.peak_r = np.maximum(self.peak_r, np.where(valid, np.abs(r), -np.inf).max(axis=0))
        if self.window is not None:
            w0, w1 = self.window
            inw = valid & (tt >= w0 - _EPS) & (tt <= w1 + _EPS)
            self.win += inw.sum(axis=0)
            self.win_max = np.maximum(self.win_max, np.where(inw, err, -np.inf).max(axis=0))
        if finite is None:
            finite = np.isfinite(err) & np.isfinite(u) & np.isfinite(r)
            finite &= np.isfinite(tau_u) & np.isfinite(tau_r)
        self.finite &= np.where(valid, finite, True).all(axis=0)
        self.samples += valid.sum(axis=0)
        if link is not None:
            self.link_seen = True
            self.age_sum += np.where(valid, link[0], 0.0).sum(axis=0)
            self.age_max = np.maximum(self.age_max, np.where(valid, link[0], 0.0).max(axis=0))
            counts = np.where(valid, link[1:], 0.0).max(axis=1)  # cumulative: the last is largest
            self.link_counts = np.maximum(self.link_counts, counts)
        if command is not None:
            self._chatter(t, np.asarray(command, dtype=float), late & valid)
        if navigation is not None:  # NaN: a run of a batch that reads the truth
            measured = valid & ~np.isnan(navigation).any(axis=0)
            self.nav_samples += measured.sum(axis=0)
            self.nav_sumsq += np.where(measured, np.square(navigation), 0.0).sum(axis=1)
        if actuators is not None and self.actuators:
            self._actuator_rates(t, np.asarray(actuators, dtype=float), valid, late)

    def _chatter(self, t: FloatArray, cmd: FloatArray, late: BoolArray) -> None:
        """The command's total variation and sign reversals and the quantizer's switches, over
        the steps into late samples (the transient excluded, as for the RMS).
        """
        self.cmd_seen = True
        prev, dt = _previous(self.cmd_prev, t, cmd)
        step = late & (dt > 0.0)[:, None]
        self.late_time += np.where(step, dt[:, None], 0.0).sum(axis=0)
        self.late_steps += step.sum(axis=0)
        mu, mu_prev = cmd[:2], prev[:2]
        self.mu_tv += np.where(step, np.abs(mu - mu_prev), 0.0).sum(axis=1)
        self.mu_reversals += (step & (mu * mu_prev < 0.0)).sum(axis=1)
        self.q_switches += (step & (cmd[2:] != prev[2:])).sum(axis=1)
        self.cmd_prev = (float(t[-1]), cmd[:, -1].copy())

    def _actuator_rates(
        self, t: FloatArray, states: FloatArray, valid: BoolArray, late: BoolArray
    ) -> None:
        """Peak ``|state rate|`` between consecutive samples (rad/s^2 for a shaft, rad/s for a
        fin) and the travel ``sum |state step|`` over the late window: the actuator wear a
        command's chatter causes.
        """
        prev, dt = _previous(self.act_prev, t, states)
        with np.errstate(invalid="ignore"):
            rate = np.abs(states - prev) / np.where(dt > 0.0, dt, np.inf)[None, :, None]
        rate = np.where(valid[None] & np.isfinite(rate), rate, 0.0)
        self.act_peak = np.maximum(self.act_peak, rate.max(axis=1))
        travel = np.abs(states - prev)
        self.act_travel += np.where((valid & late)[None] & np.isfinite(travel), travel, 0.0).sum(1)
        self.act_prev = (float(t[-1]), states[:, -1].copy())

    def _settle(self, last: int, count: int, t_all: FloatArray) -> float | None:
        if count == 0:
            return None
        if last < 0:
            return float(t_all[0])
        if last + 1 < count:
            return float(t_all[last + 1])
        return None

    def result(self, i: int, switches: Mapping[str, int]) -> dict[str, Any]:
        """The metrics of run ``i`` (the keys of ``metrics.json`` that depend on the signals).

        ``rms_error_m`` (RMS of the error over [20 s, end]), ``settle_time_s`` (first time after
        which the error stays below 1 m up to the fault time, ``None`` if never),
        ``max_error_post_fault_m`` (max over [fault, end]), ``tau_u_range``, ``tau_r_range``
        ([min, max] over [20 s, end]), ``peak_surge_speed_m_s``, ``peak_yaw_rate_rad_s``,
        ``quantizer_switches``, ``all_finite``, ``actuator_peak_rate`` (per actuator, the peak
        rate of its state between samples; ``None`` for ideal actuators), the chatter over [20 s,
        end] (:meth:`chatter`), ``link`` (the command link's ``sent``,
        ``delivered``, ``lost``, ``late``, ``duplicated`` and the applied command's
        ``age_mean_s`` / ``age_max_s``; ``None`` for a record without the link's signals),
        ``navigation_error_rms`` (per state quantity, the RMS over the run of what the controller
        read minus the truth: m, rad, m/s, rad/s; ``None`` for a run that read the truth). A
        window with no samples gives ``None``.
        """
        t_all = np.concatenate(self.times) if self.times else np.zeros(0)
        has = int(self.samples[i]) > 0
        late = int(self.late[i]) > 0

        def rng(k: int) -> list[float] | None:
            return [float(self.tau_min[k, i]), float(self.tau_max[k, i])] if late else None

        return {
            "rms_error_m": math.sqrt(float(self.sumsq[i]) / int(self.late[i])) if late else None,
            "settle_time_s": self._settle(int(self.last_out[i]), int(self.pre[i]), t_all),
            "max_error_post_fault_m": float(self.post_max[i]) if int(self.post[i]) else None,
            "quantizer_switches": {k: int(v) for k, v in switches.items()},
            "tau_u_range": rng(0),
            "tau_r_range": rng(1),
            "peak_surge_speed_m_s": float(self.peak_u[i]) if has else None,
            "peak_yaw_rate_rad_s": float(self.peak_r[i]) if has else None,
            "all_finite": bool(self.finite[i]),
            "actuator_peak_rate": (
                {
                    a: float(v) if has else None
                    for a, v in zip(self.actuators, self.act_peak[:, i], strict=True)
                }
                if self.actuators
                else None
            ),
            **self.chatter(i),
            "link": self._link(i) if self.link_seen else None,
            "navigation_error_rms": self._navigation(i),
        }

    def chatter(self, i: int) -> dict[str, Any]:
        """Run ``i``'s chatter over [20 s, end] per channel: ``mu_total_variation_per_s``
        (``sum |mu_k - mu_k-1|`` per second: N/s, N m/s), ``mu_reversal_share`` (the share of
        steps where ``mu`` changes sign), ``quantizer_switches_per_s`` (``Q(mu)`` changes per
        second), and per actuator ``actuator_travel`` (``sum |state step|``: rad/s of shaft
        speed, rad of a fin); ``None`` without samples there (or without actuators).
        """
        span, steps = float(self.late_time[i]), float(self.late_steps[i])
        ok = self.cmd_seen and span > 0.0

        def pair(values: FloatArray, per: float) -> dict[str, float] | None:
            return {c: float(values[j, i]) / per for j, c in enumerate("ur")} if ok else None

        travel = {
            a: float(v) if ok else None
            for a, v in zip(self.actuators, self.act_travel[:, i], strict=True)
        }
        return {
            "mu_total_variation_per_s": pair(self.mu_tv, span),
            "mu_reversal_share": pair(self.mu_reversals, steps),
            "quantizer_switches_per_s": pair(self.q_switches, span),
            "actuator_travel": travel if self.actuators else None,
        }

    def _navigation(self, i: int) -> dict[str, float] | None:
        n = int(self.nav_samples[i])
        if not n:
            return None
        sums = zip(STATE_NAMES, self.nav_sumsq[:, i], strict=True)
        return {q: math.sqrt(float(v) / n) for q, v in sums}

    def _link(self, i: int) -> dict[str, Any]:
        names = [name.removeprefix("link_") for name in LINK_FIELDS[1:]]
        counts = {k: int(v) for k, v in zip(names, self.link_counts[:, i], strict=True)}
        n = int(self.samples[i])
        return counts | {
            "age_mean_s": float(self.age_sum[i]) / n if n else None,
            "age_max_s": float(self.age_max[i]) if n else None,
        }

    def convergence(self, i: int) -> dict[str, Any]:
        """Run ``i``'s error over the window (``window_error_max_m``) and its settle time into
        the tolerance band (``settle_tol_time_s``: last entry into ``err <= tol``).
        """
        t_all = np.concatenate(self.times) if self.times else np.zeros(0)
        return {
            "window_error_max_m": float(self.win_max[i]) if int(self.win[i]) else None,
            "settle_tol_time_s": (
                self._settle(int(self.last_out_tol[i]), int(self.samples[i]), t_all)
                if self.tol is not None
                else None
            ),
        }


def acted_changes(changes: Sequence[tuple[float, float | None]], end: float) -> list[int]:
    """Which announced changes of a run's faults acted: the indices of ``changes``, each
    ``(acts_from, onset)`` in the order they took effect (the time from which the faults in
    force after it apply, and the first time one of them acts, ``None`` for none), whose onset
    comes before the next change takes effect and no later than ``end`` (the record's last
    sample). A change that only clears a fault, or one undone before it acted, did not act.
    """
    out = []
    for i, (_, onset) in enumerate(changes):
        after = changes[i + 1][0] if i + 1 < len(changes) else math.inf
        if onset is not None and onset < after and onset <= end + _EPS:
            out.append(i)
    return out


def fault_onset(
    scheduled: float | None,
    acting: Iterable[float] = (),
    changes: Sequence[tuple[float, float | None]] = (),
    end: float = math.inf,
) -> float | None:
    """A run's fault time (``fault_time_s``, where the post-fault metrics start): the earliest of
    ``scheduled`` (the earliest start of a fault the scenario schedules, ``None``: none), the
    first of ``acting`` (the times of the samples whose recorded truth shows a fault acting: the
    actuator channel's, ``auv/fault_truth``) and the onset of each change in ``changes`` that
    acted (:func:`acted_changes`: the plant's live changes, whose faults no per-sample topic
    carries). ``None``: no fault, scheduled or live.
    """
    onsets = [] if scheduled is None else [scheduled]
    onsets += [min(acting, default=math.inf)]
    onsets += [onset for i in acted_changes(changes, end) if (onset := changes[i][1]) is not None]
    first = min(onsets)
    return first if math.isfinite(first) else None


def compute_metrics(
    series: Mapping[str, FloatArray],
    fault_time: float | None,
    switches: Mapping[str, int],
) -> dict[str, Any]:
    """The metrics of ``metrics.json`` that depend on the signals, of one run.

    Args:
        series: time series with at least ``t, x1, y1, x_d, y_d, u, r, tau_u, tau_r``.
        fault_time: first scheduled fault (s), or ``None`` for a healthy run.
        switches: quantizer output switches per channel.

    Returns:
        :meth:`MetricsAccumulator.result` of the run; ``all_finite`` over every signal (internals
        that are NaN throughout, as a controller that does not report them, excepted).

    """
    names = actuator_state_names(series)
    acc = MetricsAccumulator(1, math.inf if fault_time is None else fault_time, actuators=names)
    col = {k: np.asarray(series[k], dtype=float)[:, None] for k in ("u", "r", "tau_u", "tau_r")}
    every = np.array([[all_finite(series)]] * len(series["t"]), dtype=bool).reshape(-1, 1)
    acc.update(
        np.asarray(series["t"], dtype=float),
        tracking_error(series)[:, None],
        col["u"],
        col["r"],
        col["tau_u"],
        col["tau_r"],
        finite=every,
        link=(
            np.stack([np.asarray(series[k], dtype=float)[:, None] for k in LINK_FIELDS])
            if all(k in series and np.all(np.isfinite(series[k])) for k in LINK_FIELDS)
            else None
        ),
        actuators=np.stack([np.asarray(series[f"act_{a}_state"], float)[:, None] for a in names])
        if names
        else None,
        command=np.stack([np.asarray(series[k], float)[:, None] for k in COMMAND_SIGNALS]),
        navigation=navigation_error(
            [series[k][:, None] for k in NAV_SIGNALS], [series[k][:, None] for k in STATE_NAMES]
        )
        if NAV_SIGNALS[0] in series
        else None,
    )
    return acc.result(0, switches)


def _previous(
    last: tuple[float, FloatArray] | None, t: FloatArray, values: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``values`` (``(k, m, n)``) one sample earlier, across blocks (``last``: the previous
    block's last time and values; the first sample is its own predecessor), and the time step
    into each sample.
    """
    t0, v0 = last if last is not None else (t[0], values[:, 0])
    return np.concatenate([v0[:, None], values[:, :-1]], axis=1), np.diff(t, prepend=t0)


def actuator_state_names(signals: Sequence[str] | Mapping[str, Any]) -> list[str]:
    """The actuators of a record, from its ``act_NAME_state`` signals, in their order."""
    return [k[4:-6] for k in signals if k.startswith("act_") and k.endswith("_state")]


def all_finite(series: Mapping[str, FloatArray]) -> bool:
    """Whether every recorded sample of every signal is finite (NaN-padded internals excepted)."""
    return all(np.all(np.isfinite(v)) for v in series.values())
