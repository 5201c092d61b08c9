"""A run from its bag alone: time series, ``metrics.json``, fault timeline and link traffic.

The launcher (``auv-ftc sil``) and the offline simulator (``auv-ftc sim --bag``) both put two
``/diagnostics`` messages from ``/sil_supervisor`` into the bag: ``run_info`` (scenario,
controller, variant, Ts, duration, scheduled fault time, ``l``) at the start and ``run_end``
(wall time, exit codes) at the end. Everything else comes from the recorded topics, so
``auv-ftc analyze`` recomputes exactly the live run's metrics.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterEvent
from rclpy.serialization import deserialize_message

from auv_ftc_ros.apps.analysis.series import series_from_raw, switches_from_series
from auv_ftc_ros.builders.offline import assemble_metrics
from auv_ftc_ros.builders.recording.bag import BagContents, read_bag
from auv_ftc_ros.builders.recording.run_facts import RUN_END, RUN_INFO
from auv_ftc_ros.core.metrics import acted_changes, fault_onset
from auv_msgs_py import contract
from auv_msgs_py.cdr import unpack_labelled, unpack_wrench

DIAGNOSTIC_ARRAY = contract.DIAGNOSTICS.type_name


@dataclass
class BagRun:
    """What a bag says about its run."""

    path: Path
    info: dict[str, Any]
    end: dict[str, Any]
    series: dict[str, np.ndarray] | None
    metrics: dict[str, Any] | None
    timeline: list[dict[str, Any]] = field(default_factory=list)
    truncated: bool = False
    note: str = ""
    contents: BagContents | None = None
    counts: dict[str, Any] = field(default_factory=dict)  # record_counts: also without series

    @property
    def namespace(self) -> str:
        """The namespace of the graph that made the bag (``''`` for the root)."""
        return str(self.info.get("namespace", ""))

    @property
    def label(self) -> str:
        """``controller/variant`` for legends."""
        ctl = str(self.info.get("controller", "?"))
        return ctl + (f"/{self.info.get('variant')}" if ctl == "fxtnn" else "")


def _statuses(contents: BagContents, topic: str) -> list[tuple[int, Any]]:
    out: list[tuple[int, Any]] = []
    for data in contents.messages(topic):
        arr = deserialize_message(data, DiagnosticArray)
        ns = arr.header.stamp.sec * 1_000_000_000 + arr.header.stamp.nanosec
        out.extend((ns, st) for st in arr.status)
    return out


def _find_run_info(contents: BagContents) -> tuple[str, dict[str, Any]]:
    """The bag's diagnostics topic and the supervisor's ``run_info`` on it (the namespace of the
    graph is in it, so this is the one lookup that cannot use the contract's names directly).
    """
    for topic, type_name in contents.types.items():
        if type_name != DIAGNOSTIC_ARRAY:
            continue
        for _, st in _statuses(contents, topic):
            if st.message == RUN_INFO and st.name.endswith("/" + contract.SUPERVISOR):
                return topic, {kv.key: json.loads(kv.value) for kv in st.values}
    return contract.resolve(contract.DIAGNOSTICS.name), {}


def is_fault_parameter(name: str) -> bool:
    """A channel's fault (``fault.u.loe``), an actuator's (``actuator.port.fault.mode``) or
    any navigation error (``navigation.psi.noise``, ``navigation.psi.fault.mode``).
    """
    return name.startswith(("fault.", "navigation.")) or (
        name.startswith("actuator.") and ".fault." in name
    )


def _wall_to_simulated(contents: BagContents, namespace: str) -> Any:
    """Wall ns -> the simulated time of the last ``/clock`` the bag recorded by then (the
    sample under way; 0 before the first; the recorder logs what it receives at wall time).
    """
    from auv_msgs_py.cdr import unpack_clock

    name = contract.resolve(contract.CLOCK.name, namespace)
    wall = np.asarray(contents.log_times.get(name, []), dtype=np.int64)
    sim = np.array([unpack_clock(d) / 1e9 for d in contents.messages(name)])

    def convert(ns: int) -> float:
        i = int(np.searchsorted(wall, ns, side="right")) - 1
        return float(sim[i]) if i >= 0 else 0.0

    return convert


# a parameter event stamped within this of the wall time the recorder logged it at is stamped
# with the wall clock (the graph's own nodes keep it: apps/launcher/graph.py, OWN_NODE_PARAMS);
# a node on /clock stamps simulated time, which starts at 0
_WALL_STAMP_WINDOW_NS = 3600 * 1_000_000_000


def channel_fault_times(contents: BagContents, namespace: str = "") -> list[float]:
    """The simulated times of the samples whose recorded fault truth (``auv/fault_truth``)
    shows a fault acting on a channel (:attr:`auv_msgs_py.contract.FaultTruth.acting`).
    """
    out = []
    for data in contents.messages(contract.resolve(contract.FAULT_TRUTH.name, namespace)):
        values = unpack_labelled(data)
        (u, r), _, _ = contract.fault_truth_parts(values)
        if u.acting or r.acting:
            out.append(values["stamp_s"])
    return out


def plant_fault_changes(
    contents: BagContents, namespace: str = ""
) -> list[tuple[float, float | None, str]]:
    """The plant's announced live changes of its faults (contract.FAULTS_CHANGED), in the order
    they took effect: ``(acts_from, onset, changed names)``, simulated seconds.
    """
    plant = contract.resolve("plant", namespace)
    out = []
    for _, st in _statuses(contents, contract.resolve(contract.DIAGNOSTICS.name, namespace)):
        if st.name == plant and st.message == contract.FAULTS_CHANGED:
            vals = {kv.key: kv.value for kv in st.values}
            onset = vals[contract.ONSET_KEY]
            out.append(
                (
                    float(vals[contract.ACTS_FROM_KEY]),
                    None if onset == "none" else float(onset),
                    vals.get("changed", ""),
                )
            )
    return sorted(out, key=lambda c: c[0])


def run_fault_time(
    contents: BagContents,
    scheduled: float | None,
    series: dict[str, np.ndarray] | None,
    namespace: str = "",
) -> float | None:
    """The run's ``fault_time_s`` (:func:`auv_ftc_ros.core.metrics.fault_onset`): the scheduled
    fault's start, the first sample the recorded channel truth shows faulted and the plant's
    live changes that acted within the record, whichever is first.
    """
    end = float(series["t"][-1]) if series is not None and len(series["t"]) else math.inf
    changes = [(a, o) for a, o, _ in plant_fault_changes(contents, namespace)]
    return fault_onset(scheduled, channel_fault_times(contents, namespace), changes, end)


def fault_timeline(
    contents: BagContents, series: dict[str, np.ndarray] | None, namespace: str = ""
) -> list[dict[str, Any]]:
    """What was injected when, every entry at simulated time (``t``, s): the fault parameter
    changes of this graph's nodes from ``/parameter_events`` (at the sample under way when the
    node made the change; ``wall_time`` the wall clock's epoch seconds of it), the onsets of the
    plant's live faults it announced (contract.FAULTS_CHANGED) and the ground-truth transitions
    of ``auv/fault_truth``.
    """
    from rclpy.parameter import parameter_value_to_python

    events: list[dict[str, Any]] = []
    ours = {contract.resolve(n, namespace) for n in contract.NODES}
    wall_to_sim = _wall_to_simulated(contents, namespace)
    name = contract.PARAMETER_EVENTS.name
    logged = contents.log_times.get(name, [])
    for data, log_ns in zip(contents.messages(name), logged, strict=True):
        ev = deserialize_message(data, ParameterEvent)
        if ev.node not in ours:
            continue  # another graph on the same domain
        changed = [
            p for p in (*ev.new_parameters, *ev.changed_parameters) if is_fault_parameter(p.name)
        ]
        if not changed:
            continue
        stamp = ev.stamp.sec * 1_000_000_000 + ev.stamp.nanosec
        wall = abs(stamp - log_ns) < _WALL_STAMP_WINDOW_NS
        events.append(
            {
                "t": wall_to_sim(stamp) if wall else stamp / 1e9,
                "wall_time": (stamp if wall else log_ns) / 1e9,
                "source": f"{ev.node} parameters",
                "what": ", ".join(
                    f"{p.name}={parameter_value_to_python(p.value)}" for p in changed
                ),
            }
        )
    end = float(series["t"][-1]) if series is not None and len(series["t"]) else math.inf
    changes = plant_fault_changes(contents, namespace)
    for acted in acted_changes([(a, o) for a, o, _ in changes], end):
        acts_from, onset, names = changes[acted]
        events.append(
            {
                "t": onset,
                "source": f"{contract.resolve('plant', namespace)} fault onset",
                "what": f"a fault acts ({names}, set from t={acts_from:g} s)",
            }
        )
    if series is not None and len(series["t"]):
        for ch in contract.CHANNELS:
            g, x = series[f"gamma_{ch}"], series[f"chi_{ch}"]
            idx = np.nonzero((np.diff(g) != 0) | (np.diff(x) != 0))[0] + 1
            for i in idx:
                events.append(
                    {
                        "t": float(series["t"][i]),
                        "source": "fault truth",
                        "what": f"{ch}: gamma={g[i]:g}, chi={x[i]:g}",
                    }
                )
    return sorted(events, key=lambda e: e["t"])


def link_traffic(
    contents: BagContents, series: dict[str, np.ndarray] | None, namespace: str = ""
) -> dict[str, np.ndarray]:
    """Per whole simulated second: messages and bytes on ``auv/control/mu``, quantizer
    switches and the link model's lost and late commands (a last, partial second is left out).
    """
    stamps, sizes = [], []
    for data in contents.messages(contract.resolve(contract.MU.name, namespace)):
        ns, _ = unpack_wrench(data)
        stamps.append(ns / 1e9)
        sizes.append(len(data))
    if not stamps:
        return {}
    t = np.asarray(stamps)
    ts = float(np.median(np.diff(np.unique(t)))) if len(set(stamps)) > 1 else 1.0
    full = int(np.floor(t.max() + ts + 1e-9))  # seconds every sample of which is in the bag
    if full < 1:
        return {}
    edges = np.arange(0.0, full + 1.0)
    msgs, _ = np.histogram(t, edges)
    byts, _ = np.histogram(t, edges, weights=np.asarray(sizes, dtype=float))
    out = {"t": edges[:-1], "messages": msgs.astype(float), "bytes": byts}
    if series is not None:
        for ch in contract.CHANNELS:
            q = series[f"q_{ch}"]
            sw = series["t"][1:][np.diff(q) != 0]
            out[f"switches_{ch}"] = np.histogram(sw, edges)[0].astype(float)
        for key in ("link_lost", "link_late"):
            if key in series and np.all(np.isfinite(series[key])):
                steps = np.diff(np.concatenate([[0.0], series[key]]))
                out[key] = np.histogram(series["t"], edges, weights=steps)[0]
    return out


def record_counts(
    contents: BagContents,
    namespace: str,
    plant_report: dict[str, str],
    security: dict[str, dict[str, str]],
    final: bool = True,
) -> dict[str, Any]:
    """What a bag says about its run whether or not it has a complete sample: messages per
    topic, samples the plant published, foreign samples, what the pinned readers held, and the
    samples the actuator channel answered with its fail-safe although no command of the
    controller had that stamp (``failsafe_without_command``).

    ``final``: ``plant_report`` is the plant's last word ("finished", or "stopped" after
    Ctrl-C). When it is not (the bag has only a 1 Hz report: a last word published as the node
    goes can be lost with its writer, seen beside a lagging recorder), the count is the one of
    that report, ``samples_published_at_least``, not ``samples_published``.
    """
    out: dict[str, Any] = {"bag_truncated": contents.truncated}
    # samples of publishers the graph's pinned readers dropped, kept by the recorder
    out["foreign_commands"] = sum(
        len(contents.raw.get(contract.resolve(t.name, namespace) + contract.FOREIGN, []))
        for t in contract.COMMAND_TOPICS
    )
    out["foreign_samples"] = {
        t.removesuffix(contract.FOREIGN): len(v)
        for t, v in contents.raw.items()
        if t.endswith(contract.FOREIGN) and v
    }
    out["recorded_messages"] = {t: len(v) for t, v in contents.raw.items() if v}
    if "samples" in plant_report:
        key = "samples_published" if final else "samples_published_at_least"
        out[key] = int(plant_report["samples"])
    out["held_samples"] = sum(int(v.get("held_samples", 0)) for v in security.values())
    out["longest_hold_s"] = max(
        (float(v.get("longest_hold_s", 0.0)) for v in security.values()), default=0.0
    )
    # rings of the pinned readers whose sample came late from the GID reader (pinned.py)
    waits = sum(int(v.get("gid_reader_waits", 0)) for v in security.values())
    out["gid_reader_waits_samples"] = waits
    mu = contents.raw.get(contract.resolve(contract.MU.name, namespace), [])
    truth = contents.raw.get(contract.resolve(contract.FAULT_TRUTH.name, namespace), [])
    out["failsafe_without_command"] = 0
    if len(truth) > len(mu):  # a healthy run has a command for every answered sample
        from std_msgs.msg import Float64MultiArray

        from auv_msgs_py.convert import labelled_values

        commanded = {unpack_wrench(data)[0] for data in mu}
        unanswered = 0
        for data in truth:
            vals = labelled_values(deserialize_message(data, Float64MultiArray))
            unanswered += round(vals["stamp_s"] * 1e9) not in commanded and vals["safe"] > 0.0
        out["failsafe_without_command"] = unanswered
    return out


def analyze_bag(path: Path | str) -> BagRun:
    """Recompute the run's series and metrics from its bag."""
    contents = read_bag(path)
    topic, info = _find_run_info(contents)
    if not info:
        raise ValueError(
            f"{path}: no run_info on /diagnostics: not a bag of auv-ftc sil or sim --bag"
        )
    namespace = str(info.get("namespace", ""))
    supervisor, plant = (
        contract.resolve(contract.SUPERVISOR, namespace),
        contract.resolve("plant", namespace),
    )
    ours = {supervisor, *(contract.resolve(n, namespace) for n in contract.NODES)}
    end: dict[str, Any] = {}
    diverged: tuple[float, str] | None = None
    last_report: dict[str, str] = {}
    last_is_final = False
    security: dict[str, dict[str, str]] = {}  # node -> its pinned readers' last statistics
    recorder = contract.resolve(contract.RECORDER, namespace)
    for ns, st in _statuses(contents, topic):
        vals = {kv.key: kv.value for kv in st.values}
        if st.name in (*ours, recorder) and "held_samples" in vals:
            security[st.name] = vals
        if st.name not in ours:
            continue  # the recorder, or another graph's node on a shared topic
        if st.name == supervisor and st.message == RUN_END:
            end.update({k: json.loads(v) for k, v in vals.items()})
        elif st.message.startswith("diverged") and diverged is None:
            t = float(vals.get("t", ns / 1e9))
            diverged = (t, f"{st.name}: {st.message}")
        elif st.name == plant and st.message == "finished":
            end.setdefault("plant", vals)
        elif st.name == plant and st.message in ("running", "stopped"):
            last_report = vals  # a run stopped early (Ctrl-C) has no "finished": its "stopped"
            last_is_final = st.message == "stopped"
    series = series_from_raw(contents.raw, float(info["l"]), namespace)
    plant_report = end.get("plant", last_report)
    final = "plant" in end or last_is_final
    counts = record_counts(contents, namespace, plant_report, security, final)
    metrics = None
    if series is not None:
        metrics = assemble_metrics(
            series,
            scenario=info["scenario"],
            controller=info["controller"],
            variant=info["variant"],
            duration_s=float(info["duration_s"]),
            control_period_s=float(info["control_period_s"]),
            fault_time=run_fault_time(contents, info["fault_time_s"], series, namespace),
            switches=switches_from_series(series),
            diverged_at_s=diverged[0] if diverged else None,
            divergence_reason=diverged[1] if diverged else None,
            wall_time_s=float(end.get("wall_time_s", 0.0)),
        )
        metrics["mode"] = info.get("mode")
        if "plant_dt_s" in info:
            metrics["plant_dt_s"] = info["plant_dt_s"]
        for key in ("exit_code", "node_exit_codes", "ros_domain_id", "scheduling"):
            if key in end:
                metrics[key] = end[key]
        if end.get("cpu_s") and len(series["t"]):
            metrics["cpu_us_per_sample"] = {
                n: round(1e6 * float(s) / len(series["t"]), 1) for n, s in end["cpu_s"].items()
            }
        for key in ("latency_median_ms", "latency_p99_ms", "latency_max_ms", "deadline_misses"):
            if key in plant_report:
                metrics[key] = float(plant_report[key])
        metrics.update(counts)
        if {"samples_published", "samples_published_at_least"} & counts.keys():
            metrics["samples_recorded_complete"] = len(series["t"])
    return BagRun(
        Path(path),
        info,
        end,
        series,
        metrics,
        fault_timeline(contents, series, namespace),
        contents.truncated,
        contents.note,
        contents,
        counts,
    )
