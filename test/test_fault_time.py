"""A live fault is a fault: the run's ``fault_time_s`` (where the post-fault metrics start) and its
fault timeline on simulated time, from synthetic records (the rule, the bag's time bases) and from
``auv-ftc sim --set``. The graph's own live faults (channel, actuator, navigation) are checked in
the SIL tests that set them: test_sil.py, test_vehicle.py, test_navigation.py
(:func:`assert_live_fault_measured`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, ParameterValue
from rclpy.serialization import serialize_message

from auv_ftc_ros.apps.analysis.bag_run import fault_timeline, run_fault_time
from auv_ftc_ros.builders.offline import configure, run_offline
from auv_ftc_ros.builders.recording.bag import BagContents
from auv_ftc_ros.builders.scenario import Scenario
from auv_ftc_ros.core.metrics import acted_changes, fault_onset
from auv_msgs_py import contract
from auv_msgs_py.cdr import pack_clock, pack_labelled
from auv_plant_sim.navigation import NavFault
from auv_plant_sim.vehicle import ActuatorFault

TS_NS = 10_000_000  # the control period of the synthetic records (s: 0.01)
WALL0_NS = 1_798_151_600_000_000_000  # a wall clock's epoch ns, as the graph's nodes stamp


def analyzed(bag: Path, out: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``auv-ftc analyze BAG --out OUT --no-figures`` (its entry point, in this process: the
    same code as the command, without a second interpreter's start-up): its ``metrics.json``
    and timeline.
    """
    from auv_ftc_ros.apps.cli import main

    assert main(["analyze", str(bag), "--out", str(out), "--no-figures"]) == 0
    return (
        json.loads((out / "metrics.json").read_text()),
        json.loads((out / "fault_timeline.json").read_text()),
    )


def assert_live_fault_measured(run: Path, acted_at: float) -> None:
    """A SIL run into ``run`` with a fault set live that first acted on the sample at
    ``acted_at`` (s, simulated): its ``metrics.json`` and ``auv-ftc analyze``'s of the same bag
    both give ``fault_time_s`` at that sample and the same finite post-fault error, and every
    entry of both timelines is on the run's simulated time base (``wall_time`` beside it).
    """
    live = json.loads((run / "metrics.json").read_text())
    again, timeline = analyzed(run / "bag", run / "analyzed")
    end = float(np.load(run / "timeseries.npz")["t"][-1])
    for m in (live, again):
        assert m["fault_time_s"] is not None, m
        assert abs(m["fault_time_s"] - acted_at) < 1e-9, (m["fault_time_s"], acted_at)
        assert math.isfinite(m["max_error_post_fault_m"]), m
    assert again["max_error_post_fault_m"] == live["max_error_post_fault_m"]
    assert timeline == json.loads((run / "fault_timeline.json").read_text())
    assert timeline and all(-1e-9 <= e["t"] <= end + 1e-9 for e in timeline), timeline
    assert all("wall_time" in e for e in timeline if e["source"].endswith(" parameters"))


# --- the rule -------------------------------------------------------------------------------


def test_the_fault_time_is_the_first_a_fault_acted_scheduled_or_live() -> None:
    """The earliest of the scheduled start, the first faulted sample of the channel's truth and
    the onset of a live plant change that acted; a change that only clears, one undone before
    it acts and one whose onset lies past the record are no onset.
    """
    assert fault_onset(None) is None
    assert fault_onset(40.0, [40.0, 40.01]) == 40.0  # scheduled: the truth follows it
    assert fault_onset(40.0, [12.34, 40.0]) == 12.34  # a live channel fault before it
    assert fault_onset(None, [], [(5.0, 5.0)], end=10.0) == 5.0  # a thruster set dead at 5 s
    assert fault_onset(None, [], [(5.0, None)], end=10.0) is None  # a change that only clears
    # set from 3 s to act at 8 s, cleared at 6 s: never acted; the next one acts at 7 s
    changes: list[tuple[float, float | None]] = [(3.0, 8.0), (6.0, None), (7.0, 7.0)]
    assert acted_changes(changes, end=10.0) == [2]
    assert fault_onset(None, [9.0], changes, end=10.0) == 7.0
    assert fault_onset(None, [], [(3.0, 12.0)], end=10.0) is None  # after the last sample
    assert fault_onset(2.0, [], [(1.0, 1.5)], end=10.0) == 1.5


def test_a_plant_fault_acts_from_its_start_or_from_when_it_was_set() -> None:
    """What the plant announces as onset: the later of the fault's start and the sample from
    which the change acts; a navigation fault whose window has passed never acts.
    """
    assert ActuatorFault().onset_from(3.0) is None
    assert ActuatorFault(mode="dead").onset_from(3.0) == 3.0
    assert ActuatorFault(mode="dead", start=5.0).onset_from(3.0) == 5.0
    assert NavFault(mode="stuck").onset_from(3.0) == 3.0
    assert NavFault(mode="bias", start=1.0, duration=1.0).onset_from(3.0) is None
    assert NavFault(mode="bias", start=1.0, duration=5.0).onset_from(3.0) == 3.0


def test_a_scheduled_fault_from_set_counts_in_sim() -> None:
    """``auv-ftc sim --set``: a channel fault's start, an actuator's and a navigation fault's
    (``plant.navigation.Q.fault.*``) are the run's fault time, with a post-fault error.
    """
    quick = [
        "actuator_channel.fault.u.enabled=false",
        "actuator_channel.fault.r.enabled=false",
    ]
    paper, otter = Scenario.load("paper"), Scenario.load("otter")
    port, psi = "plant.actuator.port.fault", "plant.navigation.psi.fault"
    cases = [
        (paper, ["actuator_channel.fault.r.enabled=true", "actuator_channel.fault.r.start=1.5"]),
        (otter, [f"{port}.mode=dead", f"{port}.start=1.25"]),
        (paper, [f"{psi}.mode=bias", f"{psi}.value=0.1", f"{psi}.start=2.0"]),
    ]
    for (scenario, sets), start in zip(cases, (1.5, 1.25, 2.0), strict=True):
        m = run_offline(configure(scenario, duration=3.0, overrides=[*quick, *sets])).metrics
        assert m["fault_time_s"] == start, (sets, m["fault_time_s"])
        assert math.isfinite(m["max_error_post_fault_m"]), sets


# --- a bag's record, synthetic ---------------------------------------------------------------


def _status(node: str, message: str, entries: dict[str, str]) -> bytes:
    arr = DiagnosticArray()
    st = DiagnosticStatus(name=node, message=message)
    st.values = [KeyValue(key=k, value=v) for k, v in entries.items()]
    arr.status = [st]
    return bytes(serialize_message(arr))


def _event(node: str, stamp_ns: int, name: str, value: str) -> bytes:
    ev = ParameterEvent(node=node)
    ev.stamp.sec, ev.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    ev.changed_parameters = [Parameter(name=name, value=v)]
    return bytes(serialize_message(ev))


def test_a_bag_s_live_faults_and_timeline_are_on_simulated_time() -> None:
    """A real-time graph's record, written by hand: 100 samples, the recorder logging each
    ``/clock`` 2 ms after its sample's wall time. The actuator channel's fault set at the wall
    time of sample 30 (its truth faulted from sample 31), the plant's thruster set dead at
    sample 60 (announced acting from there): the fault time is sample 31's, every timeline entry
    is at simulated time, the wall time beside it.
    """
    clock, truth = (
        contract.resolve(contract.CLOCK.name),
        contract.resolve(contract.FAULT_TRUTH.name),
    )
    diag, events = contract.resolve(contract.DIAGNOSTICS.name), contract.PARAMETER_EVENTS.name
    raw: dict[str, list[bytes]] = {clock: [], truth: [], diag: [], events: []}
    logged: dict[str, list[int]] = {k: [] for k in raw}

    def put(topic: str, log_ns: int, data: bytes) -> None:
        raw[topic].append(data)
        logged[topic].append(log_ns)

    for k in range(100):
        wall = WALL0_NS + k * TS_NS
        put(clock, wall + 2_000_000, pack_clock(k * TS_NS))
        row = [0.0] * len(contract.FAULT_TRUTH_FIELDS)
        row[:3] = [k * TS_NS / 1e9, 0.5 if k >= 31 else 1.0, 1.0]
        put(truth, wall + 3_000_000, pack_labelled(contract.FAULT_TRUTH_LABEL, row))
        # each change made 4 ms into its sample's wall period, logged 1 ms later
        if k == 30:
            ev = _event("/actuator_channel", wall + 4_000_000, "fault.u.loe", "0.5")
            put(events, wall + 5_000_000, ev)
        if k == 60:
            ev = _event("/plant", wall + 4_000_000, "actuator.port.fault.mode", "dead")
            put(events, wall + 5_000_000, ev)
            said = {contract.ACTS_FROM_KEY: "0.6", contract.ONSET_KEY: "0.6", "changed": "port"}
            put(diag, wall + 5_000_000, _status("/plant", contract.FAULTS_CHANGED, said))
    contents = BagContents(Path("synthetic"), raw=raw, log_times=logged)
    series = {"t": np.arange(100) * 0.01}
    assert run_fault_time(contents, None, series) == 0.31
    assert run_fault_time(contents, 0.2, series) == 0.2  # a scheduled fault before both
    timeline = fault_timeline(contents, None)
    channel, plant, onset_entry = timeline
    assert channel["t"] == 0.30 and channel["source"] == "/actuator_channel parameters"
    assert abs(channel["wall_time"] - (WALL0_NS + 30 * TS_NS + 4_000_000) / 1e9) < 1e-6
    assert plant["t"] == 0.60 and plant["source"] == "/plant parameters"
    assert onset_entry["t"] == 0.6 and onset_entry["source"] == "/plant fault onset"
