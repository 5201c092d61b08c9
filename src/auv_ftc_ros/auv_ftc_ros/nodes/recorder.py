"""``recorder`` node: every topic of the contract, ``/parameter_events`` and ``/rosout``, raw,
into a rosbag2 directory (``metadata.yaml`` + MCAP, Jazzy type hashes, offered QoS recorded).

Messages are written as the CDR bytes DDS delivered (``raw=True``: no decoding), stamped with the
system-clock receive time like ``ros2 bag record``. The per-topic counts (and ``ready`` once every
per-sample topic has a matched publisher) are on ``/diagnostics`` every second, and in the bag's
``custom_data`` when it is closed (SIGINT/SIGTERM close it cleanly; after a SIGKILL,
``auv-ftc analyze`` still reads every complete chunk).
"""

from __future__ import annotations

from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from auv_ftc_ros.recording.bag import CONTRACT_TYPES, BagWriter, QosSpec
from auv_msgs_py import contract as c
from auv_msgs_py.node_tools import (
    LEVEL_OK,
    ParamSpec,
    declare,
    diagnostic,
    diagnostics_publisher,
    run,
)

EXTRA_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def recorder_specs() -> list[ParamSpec]:
    """The recorder's parameters."""
    return [
        ParamSpec("output", "bag", "bag directory to create (must not exist)", read_only=True),
        ParamSpec("topics", list(CONTRACT_TYPES), "topics to record", read_only=True),
    ]


class RecorderNode(Node):
    """Records raw messages into a rosbag2 directory (see module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        self.specs = recorder_specs()
        vals = declare(self, self.specs)
        unknown = set(vals["topics"]) - set(CONTRACT_TYPES)
        if unknown:
            raise ValueError(f"recorder: unknown topics {sorted(unknown)}")
        self.bag = BagWriter(vals["output"])
        self._wall = Clock(clock_type=ClockType.SYSTEM_TIME)
        qos_by_topic = {t.name: t.qos for t in c.TOPICS}
        self.pub_diag = diagnostics_publisher(self)
        for topic in vals["topics"]:
            msg_cls = _message_class(CONTRACT_TYPES[topic])
            qos = qos_by_topic.get(topic, EXTRA_QOS)
            self.create_subscription(msg_cls, topic, self._callback(topic), qos, raw=True)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._report, clock=steady)
        # "ready" once every per-sample topic of the graph has a matched publisher, so a run
        # started after it loses nothing to late matching
        self._per_sample = {t.name for t in c.TOPICS if t.publisher in c.NODES} & set(
            vals["topics"]
        )
        self._subs = {s.topic_name: s for s in self.subscriptions}
        self.ready = False
        self._ready_timer = self.create_timer(0.1, self._check_ready, clock=steady)
        self.get_logger().info(f"recording {len(vals['topics'])} topics into {vals['output']}")

    def _offered_qos(self, topic: str) -> list[QosSpec]:
        infos = self.get_publishers_info_by_topic(topic)
        specs = [
            QosSpec(
                reliable=i.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
                transient_local=i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                depth=int(i.qos_profile.depth),
            )
            for i in infos
        ]
        return specs or [QosSpec()]

    def _callback(self, topic: str) -> Any:
        msgtype = CONTRACT_TYPES[topic]
        bag = self.bag
        now = self._wall.now

        def cb(data: bytes) -> None:
            if topic not in bag.counts:
                bag.add_topic(topic, msgtype, self._offered_qos(topic))
            bag.write(topic, now().nanoseconds, data)

        return cb

    def _check_ready(self) -> None:
        if all(self._subs[t].get_publisher_count() >= 1 for t in self._per_sample):
            self.ready = True
            self._ready_timer.cancel()
            self.pub_diag.publish(diagnostic(self, LEVEL_OK, "ready", dict(self.bag.counts)))

    def _report(self) -> None:
        # repeated every second: a reader that joins late (the launcher) still learns "ready"
        state = "ready" if self.ready else "matching publishers"
        self.pub_diag.publish(diagnostic(self, LEVEL_OK, state, dict(self.bag.counts)))

    def destroy_node(self) -> None:
        """Close the bag (metadata.yaml, summary) before the node goes."""
        if not self.bag.closed:
            counts = dict(self.bag.counts)
            self.bag.close({f"recorded{t.replace('/', '.')}": str(n) for t, n in counts.items()})
            self.get_logger().info(f"bag closed: {sum(counts.values())} messages, {counts}")
        super().destroy_node()


def _message_class(msgtype: str) -> type:
    import importlib

    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def main(args: list[str] | None = None) -> int:
    """``ros2 run auv_ftc_ros recorder --ros-args -p output:=my_bag``."""
    return run(RecorderNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
