"""The live view: a lock-step graph with ``--foxglove 127.0.0.1:0`` and real WebSocket clients
(``websockets``, subprotocol ``foxglove.sdk.v1``), decoding with an independent CDR decoder
(``rosbags``). One graph for every check, to keep the suite short.
"""

from __future__ import annotations

import json
import re
import signal
import struct
import time
from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_typestore
from websockets.sync.client import connect

from auv_msgs_py import contract as c
from conftest import fresh_domain, long_sil_run
from test_sil import env_for

SUBPROTOCOL = "foxglove.sdk.v1"
TS = get_typestore(Stores.ROS2_JAZZY)


def _url(out: Path) -> str:
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        log = out / "logs" / "recorder.log"  # the recorder serves the view in auv-ftc sil
        found = re.search(r"foxglove: (ws://\S+)", log.read_text() if log.exists() else "")
        if found:
            return found.group(1)
        time.sleep(0.2)
    raise AssertionError("the foxglove server never said where it listens")


class Client:
    """A minimal Foxglove WebSocket client: advertisements, subscriptions, parameters."""

    def __init__(self, url: str) -> None:
        # close_timeout: the tests close their clients after the server is gone; the default
        # (10 s) waits that long for a closing handshake that cannot come
        self._connection = connect(
            url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=20, close_timeout=1
        )
        self.ws = self._connection.__enter__()  # closed by close()
        assert self.ws.subprotocol == SUBPROTOCOL
        self.channels: dict[str, dict] = {}
        self.text: list[dict] = []
        self.by_sub: dict[int, list[tuple[int, bytes]]] = {}

    def close(self) -> None:
        self._connection.__exit__(None, None, None)

    def pump(self, seconds: float, until=None) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until and until()):
            try:
                m = self.ws.recv(timeout=max(0.01, end - time.monotonic()))
            except TimeoutError:
                return
            if isinstance(m, bytes):
                op, sub, t = struct.unpack_from("<BIQ", m)
                if op == 1:
                    self.by_sub.setdefault(sub, []).append((t, m[13:]))
                continue
            msg = json.loads(m)
            if msg["op"] == "advertise":
                self.channels.update({ch["topic"]: ch for ch in msg["channels"]})
            else:
                self.text.append(msg)

    def subscribe(self, sub_id: int, topic: str) -> None:
        chan = self.channels[topic]["id"]
        request = {"op": "subscribe", "subscriptions": [{"id": sub_id, "channelId": chan}]}
        self.ws.send(json.dumps(request))

    def set_parameters(self, request_id: str, **values: object) -> dict:
        params = [
            {"name": f"/actuator_channel.{k.replace('__', '.')}", "value": v}
            for k, v in values.items()
        ]
        self.ws.send(json.dumps({"op": "setParameters", "parameters": params, "id": request_id}))
        self.pump(20, lambda: any(t.get("id") == request_id for t in self.text))
        return next(t for t in self.text if t.get("id") == request_id)


def test_live_view_relays_the_graph_and_sets_parameters_through_the_nodes(tmp_path):
    env = env_for(fresh_domain())
    with long_sil_run(tmp_path, "--no-figures", "--foxglove", "127.0.0.1:0", env=env) as proc:
        a = Client(_url(tmp_path))
        expected = {c.resolve(t.name) for t in (*c.TOPICS, *c.SCENE_TOPICS)}
        a.pump(20, lambda: expected <= set(a.channels))
        assert expected <= set(a.channels), sorted(a.channels)
        for topic in expected:
            ch = a.channels[topic]
            assert (ch["encoding"], ch["schemaEncoding"]) == ("cdr", "ros2msg"), ch
        odom_type = a.channels["/auv/odometry"]["schemaName"]
        assert odom_type == "nav_msgs/msg/Odometry"
        a.subscribe(1, "/auv/odometry")
        a.subscribe(2, "/auv/actuator/tau")
        a.subscribe(3, "/tf")
        a.pump(20, lambda: all(len(a.by_sub.get(i, [])) >= 50 for i in (1, 2, 3)))

        good = a.set_parameters("good", fault__u__loe=0.5, fault__u__start=0.0)
        assert {p["name"]: p["value"] for p in good["parameters"]} == {
            "/actuator_channel.fault.u.loe": 0.5,
            "/actuator_channel.fault.u.start": 0.0,
        }
        bad = a.set_parameters("bad", fault__u__loe=1.5)
        assert bad["parameters"] == [
            {"name": "/actuator_channel.fault.u.loe", "type": "float64", "value": 0.5}
        ]
        status = [t for t in a.text if t["op"] == "status"]
        assert status and status[-1]["level"] == 2
        assert "fault.u.loe refused" in status[-1]["message"]
        assert "out of range" in status[-1]["message"]  # the node's own reason

        # a client that subscribes to everything and never reads must not stall the run
        b = Client(_url(tmp_path))
        b.pump(5, lambda: expected <= set(b.channels))
        for i, topic in enumerate(sorted(expected)):
            b.subscribe(100 + i, topic)
        before = len(a.by_sub[1])
        a.pump(4)
        stamps = [_stamp(d) for _, d in a.by_sub[1][before:]]
        assert len(stamps) > 100 and stamps == sorted(stamps), "the run stalled"
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=180)
        b.close()
        a.close()
    assert proc.returncode == 130, err

    s = np.load(tmp_path / "timeseries.npz")
    index = {round(t * 1e9): k for k, t in enumerate(s["t"])}
    seen = 0
    for _, data in a.by_sub[1]:
        m = TS.deserialize_cdr(data, "nav_msgs/msg/Odometry")
        k = index.get(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
        if k is not None:
            assert (m.pose.pose.position.x, m.pose.pose.position.y) == (s["x"][k], s["y"][k])
            seen += 1
    assert seen >= 100
    for _, data in a.by_sub[2][:200]:
        m = TS.deserialize_cdr(data, "geometry_msgs/msg/WrenchStamped")
        k = index[m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec]
        assert (m.wrench.force.x, m.wrench.torque.z) == (s["tau_u"][k], s["tau_r"][k])
    tf = TS.deserialize_cdr(a.by_sub[3][-1][1], "tf2_msgs/msg/TFMessage").transforms[0]
    assert (tf.header.frame_id, tf.child_frame_id) == ("odom", "base_link")
    # the valid change took effect, the refused one never did
    assert 0.5 in set(s["gamma_u"]) and 1.5 not in set(s["gamma_u"])
    assert s["gamma_r"].max() <= 1.0

    # the bag: the parameter change, and the scene in standard types, for rosbags and mcap
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "bag"]) as reader:
        counts = {con.topic: con.msgcount for con in reader.connections}
        events = [con for con in reader.connections if con.topic == "/parameter_events"]
        changed = [
            (p.name, p.value.double_value)
            for con, _, raw in reader.messages(connections=events)
            for p in reader.deserialize(raw, con.msgtype).changed_parameters
        ]
    assert ("fault.u.loe", 0.5) in changed and ("fault.u.loe", 1.5) not in changed
    assert counts["/tf"] > 10 and counts["/auv/scene/markers"] == counts["/tf"]
    with (tmp_path / "bag" / "bag.mcap").open("rb") as f:
        topics = {ch.topic for _, ch, _ in make_reader(f).iter_messages(topics=["/tf"])}
    assert topics == {"/tf"}


def _stamp(data: bytes) -> int:
    sec, nanosec = struct.unpack_from("<iI", data, 4)
    return sec * 1_000_000_000 + nanosec


def test_a_busy_port_is_a_refused_configuration(tmp_path):
    import socket
    import subprocess
    import sys

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        res = subprocess.run(
            [
                sys.executable,
                "-m",
                "auv_ftc_ros.apps.cli",
                "sil",
                "--out",
                str(tmp_path / "x"),
                "--foxglove",
                f"127.0.0.1:{port}",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert res.returncode == 2, res.stderr
    assert f"--foxglove 127.0.0.1:{port}: cannot listen there" in res.stderr
    assert not (tmp_path / "x").exists()


def test_the_shipped_layout_shows_topics_the_graph_has():
    layout = json.loads(
        (Path(__file__).parents[1] / "src/auv_ftc_ros/foxglove/auv_ftc.json").read_text()
    )
    known = {c.resolve(t.name) for t in (*c.TOPICS, *c.SCENE_TOPICS)}
    used = set()
    for cfg in layout["configById"].values():
        used |= {p["value"].split(".")[0] for p in cfg.get("paths", [])}
        used |= set(cfg.get("topics", {}))
        if "topicPath" in cfg:
            used.add(cfg["topicPath"])
        if "topicToRender" in cfg:
            used.add(cfg["topicToRender"])
    assert used and used <= known, used - known
    panels = {name.split("!")[0] for name in layout["configById"]}
    assert {"3D", "Plot", "Parameters", "DiagnosticSummary", "RawMessages"} <= panels


def test_the_standalone_foxglove_node_reads_a_running_graph(tmp_path):
    """``ros2 run auv_ftc_ros foxglove`` (Docker, a ROS install): its own readers, on demand."""
    import subprocess
    import sys

    env = env_for(fresh_domain())
    with long_sil_run(tmp_path / "run", "--no-figures", env=env) as proc:
        log = (tmp_path / "foxglove.log").open("w")
        node = subprocess.Popen(
            [sys.executable, "-m", "auv_ftc_ros.nodes.foxglove", "--ros-args", "-p", "port:=0"],
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        try:
            deadline, url = time.monotonic() + 30, None
            while url is None and time.monotonic() < deadline:
                found = re.search(r"foxglove: (ws://\S+)", (tmp_path / "foxglove.log").read_text())
                url = found.group(1) if found else None
                time.sleep(0.2)
            assert url, (tmp_path / "foxglove.log").read_text()
            client = Client(url)
            client.pump(10, lambda: "/auv/odometry" in client.channels)
            client.subscribe(1, "/auv/odometry")
            client.pump(15, lambda: len(client.by_sub.get(1, [])) >= 20)
            stamps = [_stamp(d) for _, d in client.by_sub.get(1, [])]
            assert len(stamps) >= 20 and stamps == sorted(stamps)
            client.close()
        finally:
            node.send_signal(signal.SIGINT)
            node.wait(timeout=30)
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=120)
    assert node.returncode == 0, (tmp_path / "foxglove.log").read_text()
    assert "Traceback" not in (tmp_path / "foxglove.log").read_text()
