"""``recorder`` node: every topic of the contract, ``/parameter_events`` and ``/rosout``, raw,
into a rosbag2 directory (``metadata.yaml`` + MCAP, Jazzy type hashes, offered QoS recorded).

Messages are written as the CDR bytes DDS delivered (``raw=True``: no decoding), stamped with the
system-clock receive time like ``ros2 bag record``. The per-topic counts (and ``ready`` once every
per-sample topic has a matched publisher) are on ``/diagnostics`` every :data:`REPORT_PERIOD_S`,
and in the bag's
``custom_data`` when it is closed (SIGINT/SIGTERM close it cleanly; after a SIGKILL,
``auv-ftc analyze`` still reads every complete chunk).

The per-sample topics and ``/clock`` are pinned to their contract publisher (``auv/control/mu``
to ``security.mu_sources``, the channel's list): a sample of any other publisher is kept as
evidence, under the hidden sibling topic ``TOPIC/_foreign`` (:data:`auv_msgs_py.contract.FOREIGN`),
so the bag's own topics hold exactly what the graph used and ``auv-ftc analyze`` counts the rest.

When it closes the bag it adds the run's 3D scene (``/tf``, ``auv/scene/markers``,
:mod:`auv_ftc_ros.builders.recording.scene`) at ``scene.rate`` frames per simulated second, from the
samples it recorded. With ``foxglove.enabled`` (``auv-ftc sil --foxglove``) it also serves the
live view (:class:`auv_ftc_ros.nodes.foxglove.LiveView`) from the messages it reads anyway: of a
per-sample topic a client watches, the newest sample ``foxglove.relay.rate`` times a second.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from auv_ftc_ros.builders.node_params import recorder_specs
from auv_ftc_ros.builders.recording.bag import BagWriter
from auv_ftc_ros.builders.recording.scene import SCENE_INPUTS, SceneTracker, write_scene
from auv_msgs_py import contract
from auv_msgs_py.lifecycle import destroyed_on_failure
from auv_msgs_py.node_tools import (
    LEVEL_OK,
    OFF_PATH_NICENESS,
    SourceGuard,
    declare,
    diagnostic,
    diagnostics_publisher,
    run,
    subscription,
)

# s between two reports of the counts: a finished run's launcher waits for them to reach the
# plant's sample count before it stops the graph (1 s made that wait ~0.7 s a run)
REPORT_PERIOD_S = 0.25


class RecorderNode(Node):
    """Records raw messages into a rosbag2 directory (see module docstring)."""

    @destroyed_on_failure
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        self.specs = recorder_specs()
        vals = declare(self, self.specs)
        by_name = {t.name: t for t in contract.RECORDED}
        unknown = set(vals["topics"]) - set(by_name)
        if unknown:
            raise ValueError(f"recorder: unknown topics {sorted(unknown)}")
        self.bag = BagWriter(vals["output"])
        self.pub_diag = diagnostics_publisher(self)
        self._subs: dict[str, Any] = {}
        self.guard = SourceGuard(self, self.pub_diag, vals["security.resolve_timeout"])
        self.view = None
        self._live: set[str] = set()
        self._newest: dict[str, bytes] = {}
        if vals["foxglove.enabled"]:  # auv-ftc sil --foxglove: no extra DDS reader per topic
            from auv_ftc_ros.nodes.foxglove import LiveView

            self.view = LiveView(
                self,
                vals["foxglove.host"],
                vals["foxglove.port"],
                vals["foxglove.scene.rate"],
                vals["foxglove.backlog"],
            )
        rate = vals["scene.rate"]
        self.scene = SceneTracker(round(1e9 / rate)) if rate > 0.0 else None
        # /clock too: no executor wake-up a sample for it (docs/performance.md: the recorder's
        # CPU a sample), and a stranger's clock stays out of the bag's
        pinned = {t.name for t in (*contract.PER_SAMPLE, contract.CLOCK)}
        for name in vals["topics"]:
            topic = by_name[name]
            if name in pinned:
                sources = vals["security.mu_sources"] if topic is contract.MU else None
                # no doorbell: the recorder is off the lock-step path, and one DDS reader per
                # topic (drained by the guard's tick) saves it a callback per sample and topic
                self._subs[name] = self.guard.subscribe(
                    topic, self._callback(topic), sources, self._foreign_callback(topic), False
                ).reader
            else:  # keep-all, as the pinned readers: a slow recorder loses nothing
                self._subs[name] = subscription(self, topic, self._callback(topic), keep_all=True)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(REPORT_PERIOD_S, self._report, clock=steady)
        if self.view is not None:
            self.create_timer(0.05, self._watch, clock=steady)
            self.create_timer(1.0 / vals["foxglove.relay.rate"], self._relay_newest, clock=steady)
        # "ready" once every per-sample topic of the graph has a matched publisher, so a run
        # started after it loses nothing to late matching
        required = {t.name for t in contract.PER_SAMPLE if t not in contract.OPTIONAL}
        self._per_sample = required & set(vals["topics"])
        self.ready = False
        self._ready_timer = self.create_timer(0.1, self._check_ready, clock=steady)
        self.get_logger().info(f"recording {len(vals['topics'])} topics into {vals['output']}")

    def _offered_qos(self, topic: contract.Topic) -> list[contract.QosSpec]:
        infos = self.get_publishers_info_by_topic(
            contract.resolve(topic.name, self.get_namespace())
        )
        specs = [
            contract.QosSpec(
                reliable=i.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
                transient_local=i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                depth=int(i.qos_profile.depth),
            )
            for i in infos
        ]
        return specs or [topic.qos]

    def _callback(self, topic: contract.Topic) -> Any:
        bag = self.bag
        # the system clock, as rclpy's SYSTEM_TIME, without its Time objects (py-spy: Clock.now
        # was a tenth of the recorder's busy time)
        now = time.time_ns
        name = contract.resolve(topic.name, self.get_namespace())  # as ros2 bag record names it

        scene = self.scene if topic in SCENE_INPUTS else None
        live, view, newest = self._live, self.view, self._newest
        per_sample = topic in contract.PER_SAMPLE

        def cb(data: bytes) -> None:
            if name not in bag.counts:
                bag.add_topic(name, topic.type_name, self._offered_qos(topic))
            t = now()
            bag.write(name, t, data)
            if scene is not None:
                scene.feed(topic.name, data, t)
            if view is not None and name in live:
                if per_sample:
                    newest[name] = data  # relayed by the view's timer: a viewer needs no more
                else:
                    view.relay(name, data, t)

        return cb

    def _relay_newest(self) -> None:
        for pin in self.guard.subs.values():  # the newest samples first (the tick is 50 ms)
            pin.deliver_pending()
        t, view = time.time_ns(), self.view
        for name in list(self._newest):
            data = self._newest.pop(name)
            if view is not None:
                view.relay(name, data, t)

    def _watch(self) -> None:
        """The topics some live-view client watches (the set the callbacks test, kept in place)."""
        wanted = self.view.watched() if self.view is not None else set()
        self._live.intersection_update(wanted)
        self._live.update(wanted)

    def _foreign_callback(self, topic: contract.Topic) -> Any:
        name = contract.resolve(topic.name, self.get_namespace()) + contract.FOREIGN

        def cb(data: bytes, _pub: Any) -> None:
            if name not in self.bag.counts:
                self.bag.add_topic(name, topic.type_name, [topic.qos])
            self.bag.write(name, time.time_ns(), data)

        return cb

    def _check_ready(self) -> None:
        matched = all(self._subs[t].get_publisher_count() >= 1 for t in self._per_sample)
        if matched and self.guard.resolved:  # the guard looks its sources up every tick
            self.ready = True
            self._ready_timer.cancel()
            self.pub_diag.publish(diagnostic(self, LEVEL_OK, "ready", dict(self.bag.counts)))

    def _report(self) -> None:
        # repeated: a reader that joins late (the launcher) still learns "ready"
        state = "ready" if self.ready else "matching publishers"
        self.pub_diag.publish(diagnostic(self, LEVEL_OK, state, dict(self.bag.counts)))

    def destroy_node(self) -> None:
        """Close the bag (metadata.yaml, summary) before the node goes."""
        if not self.bag.closed:
            for pin in self.guard.subs.values():  # what arrived since the guard's last tick
                pin.deliver_pending()
            if self.scene is not None:  # the scene of the whole run, from what was recorded
                write_scene(self.bag, self.scene.close(), self.get_namespace())
            counts = dict(self.bag.counts)
            self.bag.close({f"recorded{t.replace('/', '.')}": str(n) for t, n in counts.items()})
            # print, not the logger: after Ctrl-C the context is shut down, and a log call's
            # /rosout publish would leave "publisher's context is invalid" in every log
            print(
                f"[INFO] [recorder]: bag closed: {sum(counts.values())} messages, {counts}",
                flush=True,
            )
        if self.view is not None:  # after the bag: a client that does not read may slow it
            self.view.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """``ros2 run auv_ftc_ros recorder --ros-args -p output:=my_bag``."""
    return run(RecorderNode, args, niceness=OFF_PATH_NICENESS)


if __name__ == "__main__":
    raise SystemExit(main())
