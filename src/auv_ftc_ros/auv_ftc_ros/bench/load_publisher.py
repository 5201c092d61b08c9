"""Load generator for the recorder benchmark and tests: per-sample topics at a fixed rate.

``python -m auv_ftc_ros.bench.load_publisher RATE SECONDS [TOPICS]`` waits until every
topic is matched, publishes, and prints ``PUBLISHED <samples> <seconds>`` (and ``HASH <type
hash of /auv/control/mu>``). Each topic comes from a node named as its contract publisher, so the
recorder's source pinning records them as the graph's own.
"""

from __future__ import annotations

import sys
import time

import rclpy

from auv_msgs_py import contract
from auv_msgs_py.cdr import pack_wrench
from auv_msgs_py.node_tools import publisher

TOPICS = (contract.MU, contract.TAU, contract.QUANTIZED, contract.DEAD_ZONE, contract.DISTURBANCE)


def main(argv: list[str]) -> int:
    """Publish ``rate`` samples/s for ``seconds`` on the first ``topics`` wrench topics."""
    rate, seconds = float(argv[0]), float(argv[1])
    n_topics = int(argv[2]) if len(argv) > 2 else len(TOPICS)
    rclpy.init()
    nodes = {t.publisher: rclpy.create_node(t.publisher) for t in TOPICS[:n_topics]}
    node = next(iter(nodes.values()))
    pubs = [publisher(nodes[t.publisher], t) for t in TOPICS[:n_topics]]
    deadline = time.monotonic() + 30.0
    while min(p.get_subscription_count() for p in pubs) < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)  # matching in the other direction
    info = node.get_publishers_info_by_topic(contract.resolve(contract.MU.name))
    print("HASH", str(info[0].topic_type_hash), flush=True)
    t0 = time.monotonic()
    k = 0
    while k < rate * seconds:
        data = pack_wrench(k * 1_000_000, (float(k), 1.0), b"base_link")
        for p in pubs:
            p.publish(data)
        k += 1
        while time.monotonic() - t0 < k / rate:
            pass
    print("PUBLISHED", k, round(time.monotonic() - t0, 3), flush=True)
    time.sleep(1.0)
    for n in nodes.values():
        n.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
