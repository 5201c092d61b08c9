"""Recording to rosbag2 (MCAP) and analysing from the bag alone."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from auv_msgs_py import contract
from conftest import fresh_domain, long_sil_run, on_domain, wait_simulated

ROS2_BAG_INFO_FIELDS = {
    "version",
    "storage_identifier",
    "duration",
    "starting_time",
    "message_count",
    "topics_with_message_count",
    "compression_format",
    "compression_mode",
    "relative_file_paths",
    "files",
    "custom_data",
    "ros_distro",
}
TOPIC_FIELDS = {
    "name",
    "type",
    "serialization_format",
    "offered_qos_profiles",
    "type_description_hash",
}


def cli(*args, env=None, timeout=180):
    return subprocess.run(
        [sys.executable, "-m", "auv_ftc_ros.apps.cli", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


RECORDED_TYPES = {contract.resolve(t.name): t.type_name for t in contract.RECORDED}


def test_sil_bag_has_what_ros2_bag_info_reads(sil_run):
    meta = yaml.safe_load((sil_run / "bag" / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"
    ]
    assert ROS2_BAG_INFO_FIELDS <= set(meta)
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    for name in (
        "/auv/odometry",
        "/auv/control/mu",
        "/auv/actuator/tau",
        "/parameter_events",
        "/rosout",
    ):
        assert name in topics, name
        md = topics[name]["topic_metadata"]
        assert TOPIC_FIELDS <= set(md) and md["type"] == RECORDED_TYPES[name]
        assert md["type_description_hash"].startswith("RIHS01_")
        assert md["offered_qos_profiles"], name
    assert topics["/auv/control/mu"]["message_count"] == 300
    assert (
        topics["/auv/control/mu"]["topic_metadata"]["offered_qos_profiles"][0]["reliability"]
        == "reliable"
    )
    assert sum(t["message_count"] for t in topics.values()) == meta["message_count"]


def test_bag_reads_with_rosbags_anyreader_and_mcap_ros2(sil_run):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    series = np.load(sil_run / "timeseries.npz")
    with AnyReader([sil_run / "bag"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic == "/auv/odometry"]
        xs = [
            reader.deserialize(raw, conn.msgtype).pose.pose.position.x
            for conn, _, raw in reader.messages(connections=conns)
        ]
    assert np.array_equal(np.array(xs), series["x"])
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    mcap_file = next((sil_run / "bag").glob("*.mcap"))
    with mcap_file.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        mus = [
            m.wrench.force.x for *_, m in reader.iter_decoded_messages(topics=["/auv/control/mu"])
        ]
    assert np.array_equal(np.array(mus), series["mu_u"])


def test_analyze_gives_the_live_metrics(sil_run, tmp_path):
    res = cli("analyze", str(sil_run / "bag"), "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    live = json.loads((sil_run / "metrics.json").read_text())
    again = json.loads((tmp_path / "metrics.json").read_text())
    assert again == live
    # Figures 1-7, the link traffic and the scene
    assert len(list((tmp_path / "figures").glob("fig*.png"))) == 9
    timeline = json.loads((tmp_path / "fault_timeline.json").read_text())
    assert any("fault.u.loe=0.7" in e["what"] for e in timeline)  # injected via /parameter_events


def test_sim_bag_shares_the_analysis_path(tmp_path):
    res = cli("sim", "--duration", "45", "--bag", "--no-figures", "--out", str(tmp_path / "run"))
    assert res.returncode == 0, res.stderr
    res = cli("analyze", str(tmp_path / "run" / "bag"), "--out", str(tmp_path / "ana"))
    assert res.returncode == 0, res.stderr
    sim = json.loads((tmp_path / "run" / "metrics.json").read_text())
    ana = json.loads((tmp_path / "ana" / "metrics.json").read_text())
    for key in (
        "rms_error_m",
        "settle_time_s",
        "max_error_post_fault_m",
        "quantizer_switches",
        "tau_u_range",
        "peak_surge_speed_m_s",
        "peak_yaw_rate_rad_s",
        "all_finite",
    ):
        assert ana[key] == pytest.approx(sim[key], rel=1e-12), key
    assert "t=   40.000 s  fault truth: u: gamma=0.7, chi=30" in res.stdout
    # the 3D scene in standard types, 10 frames per simulated second, at the run's poses
    from rosbags.highlevel import AnyReader

    series = np.load(tmp_path / "run" / "timeseries.npz")
    with AnyReader([tmp_path / "run" / "bag"]) as reader:
        tf = [c for c in reader.connections if c.topic == "/tf"]
        frames = [
            (t, reader.deserialize(raw, c.msgtype).transforms[0])
            for c, t, raw in reader.messages(connections=tf)
        ]
        assert {c.msgtype for c in reader.connections if c.topic == "/auv/scene/markers"} == {
            "visualization_msgs/msg/MarkerArray"
        }
    assert len(frames) == 450
    for t_ns, tr in frames[::50]:
        k = round(t_ns / 1e7)
        assert (tr.transform.translation.x, tr.transform.translation.y) == (
            series["x"][k],
            series["y"][k],
        )
    assert (tmp_path / "ana" / "figures" / "fig9_scene.png").stat().st_size > 10_000


@pytest.mark.parametrize("controller", ["fxtnn", "baseline", "open_loop"])
def test_one_run_record_schema_from_sim_sil_and_analyze(sil_run, tmp_path, controller):
    """The same timeseries.npz keys whichever way the run was made (the contract's layout)."""
    run = tmp_path / "run"
    res = cli(
        "sim",
        "--controller",
        controller,
        "--duration",
        "1",
        "--bag",
        "--no-figures",
        "--out",
        str(run),
    )
    assert res.returncode == 0, res.stderr
    res = cli("analyze", str(run / "bag"), "--out", str(tmp_path / "ana"), "--no-figures")
    assert res.returncode == 0, res.stderr
    sim = list(np.load(run / "timeseries.npz").keys())
    ana = list(np.load(tmp_path / "ana" / "timeseries.npz").keys())
    reported = {"fxtnn": contract.INTERNALS_PAIRS, "open_loop": ()}.get(
        controller, ("s1", "s2", "alpha", "beta")
    )
    assert sim == ana == contract.series_keys(list(reported)), controller
    if controller == "fxtnn":  # sil_run is the fxtnn graph
        assert list(np.load(sil_run / "timeseries.npz").keys()) == sim


def _recorder(out: Path, env):
    return subprocess.Popen(
        [sys.executable, "-m", "auv_ftc_ros.nodes.recorder", "--ros-args", "-p", f"output:={out}"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def wait_recorded(env, topics, n: int, timeout: float = 120.0) -> None:
    """Until the recorder on ``env``'s domain reports (its counts on ``diagnostics``, once a
    second) at least ``n`` messages on each of ``topics``: it may lag behind a publisher on a
    loaded machine, and a Ctrl-C before it has them would cut what is still in flight.
    """
    from auv_msgs_py.node_tools import subscription

    counts: dict[str, int] = {}

    def on_diag(msg) -> None:
        for st in msg.status:
            if st.name == "/recorder":
                counts.update({kv.key: int(kv.value) for kv in st.values if kv.value.isdigit()})

    with on_domain(env, "record_waiter") as waiter:
        subscription(waiter.node, contract.DIAGNOSTICS, on_diag, raw=False)
        waiter.spin_until(
            lambda: all(counts.get(t, 0) >= n for t in topics),
            timeout,
            lambda: f"the recorder has only {counts}",
        )


def test_recorder_loses_nothing_of_a_1khz_loop_and_closes_on_sigint(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    rec = _recorder(tmp_path / "bag", env)
    pub = subprocess.run(
        [sys.executable, "-m", "auv_ftc_ros.bench.load_publisher", "1000", "3"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert pub.returncode == 0, pub.stderr
    published = int(pub.stdout.split("PUBLISHED")[1].split()[0])
    type_hash = pub.stdout.split("HASH")[1].split()[0]
    topics = (
        "/auv/control/mu",
        "/auv/actuator/tau",
        "/auv/actuator/quantized",
        "/auv/actuator/dead_zone",
        "/auv/disturbance",
    )
    wait_recorded(env, topics, published)  # nothing lost, however late (a loaded machine)
    rec.send_signal(signal.SIGINT)
    rec.wait(timeout=30)
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"
    ]
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]
    }
    for topic in topics:
        assert counts[topic] == published == 3000, (topic, counts)
    hashes = {
        t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"]
        for t in meta["topics_with_message_count"]
    }
    assert hashes["/auv/control/mu"] == type_hash  # Jazzy type hash, as rclpy announces it


# The graph's controller and a stranger on one process: each writes once the recorder's reader
# of auv/control/mu matches (or says it did not within 60 s), after a line on stdin.
FLOOD = """
import sys, time, rclpy
from auv_msgs_py import contract
from auv_msgs_py.cdr import pack_wrench
from auv_msgs_py.node_tools import publisher
rclpy.init()
mine = publisher(rclpy.create_node("controller"), contract.MU)
stray = publisher(rclpy.create_node("intruder"), contract.MU)
deadline = time.monotonic() + 60.0
while min(mine.get_subscription_count(), stray.get_subscription_count()) < 1:
    if time.monotonic() > deadline:
        print("UNMATCHED", flush=True)
        sys.exit(1)
    time.sleep(0.05)
time.sleep(1.0)
print("MATCHED", flush=True)
sys.stdin.readline()
cmd = [pack_wrench(k * 10_000_000, (1.0, 2.0), b"base_link") for k in range(SAMPLES)]
forged = [pack_wrench(k * 10_000_000, (1900.0, -1400.0), b"base_link") for k in range(SAMPLES)]
for mu, bad in zip(cmd, forged):  # far faster than a recorder takes them
    mine.publish(mu)
    for _ in range(3):
        stray.publish(bad)
print("PUBLISHED", flush=True)
time.sleep(30)
"""


def test_a_recorder_slower_than_a_flood_loses_no_command(tmp_path):
    """The controller writes 600 commands and a stranger 1800 on the same topic, far faster
    than the recorder takes them (as when a reliable reader across containers waits for the
    repair of a lost datagram): the bag has all 600. With keep-last readers the flood evicted
    the controller's samples from the history every writer shares (the bag had 432).
    """
    samples = 600
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    rec = _recorder(tmp_path / "bag", env)
    pub = subprocess.Popen(
        [sys.executable, "-c", FLOOD.replace("SAMPLES", str(samples))],
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        assert pub.stdin is not None and pub.stdout is not None
        assert pub.stdout.readline().strip() == "MATCHED"
        pub.stdin.write("go\n")
        pub.stdin.flush()
        assert pub.stdout.readline().strip() == "PUBLISHED"
        wait_recorded(env, ["/auv/control/mu"], samples, timeout=60)
    finally:
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=30)
        pub.kill()
        pub.wait(timeout=30)
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    counts = {
        t["topic_metadata"]["name"]: t["message_count"]
        for t in meta["rosbag2_bagfile_information"]["topics_with_message_count"]
    }
    assert counts["/auv/control/mu"] == samples, counts
    assert counts["/auv/control/mu/_foreign"] > 0, counts


def test_sigkill_leaves_a_readable_truncated_bag(tmp_path):
    """A recorder killed mid-run: the launcher names it (exit 3), no node logs a traceback, the
    metrics come from the truncated bag, and ``auv-ftc analyze`` reads that bag.
    """
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    run = tmp_path / "run"
    with long_sil_run(run, "--no-figures", env=env) as proc:
        wait_simulated(env, 1.0)
        bag_file = run / "bag" / "bag.mcap"
        deadline = time.monotonic() + 120
        # the writer puts a chunk on disk when it holds 1 MiB: one is then complete, with run_info
        # (a fixed simulated time was not enough on a loaded machine: an empty file, no metrics)
        while not (bag_file.exists() and bag_file.stat().st_size > 2**20):
            assert time.monotonic() < deadline, "the recorder wrote no chunk"
            time.sleep(0.1)
        pid = json.loads((run / "pids.json").read_text())["recorder"]
        os.kill(pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert "node 'recorder' died (signal SIGKILL)" in err and "no error in its log" in err
    for log in (run / "logs").glob("*.log"):
        assert "Traceback" not in log.read_text(), log.name
    m = json.loads((run / "metrics.json").read_text())  # from the truncated bag
    assert m["exit_code"] == 3 and m["bag_truncated"] is True
    assert m["real_time_factor"] is not None and m["node_exit_codes"]["plant"] == 0
    assert not (run / "bag" / "metadata.yaml").exists()
    res = cli("analyze", str(run / "bag"), "--out", str(tmp_path / "ana"), "--no-figures")
    assert res.returncode == 0, res.stderr
    assert not (tmp_path / "ana" / "figures").exists()
    assert "bag truncated" in res.stderr and "last complete chunk" in res.stderr
    m = json.loads((tmp_path / "ana" / "metrics.json").read_text())
    assert m["bag_truncated"] is True and m["simulated_s"] > 1.0
    assert "samples_published" not in m  # the plant's last word is not in it: no final count
    series = np.load(tmp_path / "ana" / "timeseries.npz")
    assert np.all(np.diff(series["t"]) > 0) and np.all(np.isfinite(series["x"]))


def test_a_run_without_a_usable_bag_still_says_how_it_ended(tmp_path):
    """A recorder killed before it put anything on disk: ``metrics.json`` holds what the
    launcher knows (exit codes, wall time) and why there is no record.
    """
    from auv_ftc_ros.apps.launcher.codes import EXIT_NODE_DIED
    from auv_ftc_ros.apps.launcher.collection import collect

    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "bag.mcap").write_bytes(b"")  # opened, never written
    res = collect(tmp_path, EXIT_NODE_DIED, "node 'recorder' died", {"recorder": -9}, 2.5)
    assert res.code == EXIT_NODE_DIED and "no usable bag" in res.message
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["exit_code"] == EXIT_NODE_DIED and m["node_exit_codes"] == {"recorder": -9}
    assert m["record_complete"] is False and "no usable bag" in m["record_problem"]
    assert m["wall_time_s"] == 2.5 and not (tmp_path / "timeseries.npz").exists()


def test_scene_frames_survive_a_reference_far_ahead_of_the_odometry():
    """The reference's samples can reach the recorder tens of frames before the odometry of the
    same stamps (a pinned reader holds, containers add latency): every frame is still built
    from its pose (a reference that came more than ``KEEP`` stamps early is dropped, not the
    frame), and the tracker never fails on a stamp it has already let go (it once did).
    """
    from auv_ftc_ros.builders.recording.scene import SceneTracker
    from auv_msgs_py.cdr import pack_odometry, pack_reference

    every = 100_000_000  # a frame every 0.1 s
    tracker = SceneTracker(every)
    stamps = [k * every for k in range(3 * SceneTracker.KEEP)]
    ahead = SceneTracker.KEEP + 10  # more stamps ahead than the tracker keeps in flight
    for i, ns in enumerate(stamps):
        for later in stamps[i : i + ahead] if i == 0 else stamps[i + ahead - 1 : i + ahead]:
            pos = (float(later), 1.0, 0.0)
            tracker.feed(contract.REFERENCE.name, pack_reference(later, pos, pos, pos, b"world"))
        state = (1.0 + i, 2.0, 0.1, 0.0, 0.0, 0.0)
        tracker.feed(contract.ODOMETRY.name, pack_odometry(ns, state, b"world", b"base_link"), ns)
    frames = tracker.close()
    assert [f.t_ns for f in frames] == stamps
    assert [f.x for f in frames] == [1.0 + i for i in range(len(stamps))]
    assert tracker.newest is not None and tracker.newest.t_ns == stamps[-1]
