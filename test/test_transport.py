"""The DDS transport of a local graph (auv_msgs_py/transport.py): loopback UDP, no shared memory,
and still reached by tools that bring ROS's own setup (shared memory and UDP).
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import pytest

from auv_msgs_py.transport import PROFILE, loopback_environment
from conftest import fresh_domain, long_sil_run, wait_simulated

GRAPH = ("plant", "reference", "actuator_channel", "controller", "recorder")


def test_the_loopback_profile_is_chosen_unless_the_environment_chose():
    got = loopback_environment({})
    assert got == {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
        "FASTRTPS_DEFAULT_PROFILES_FILE": str(PROFILE),
    }
    assert PROFILE.is_file()
    assert loopback_environment({"AUV_FTC_DDS_TRANSPORT": "udp"}) == got
    assert loopback_environment({"AUV_FTC_DDS_TRANSPORT": "shm"}) == {}
    assert loopback_environment({"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"}) == {}
    assert loopback_environment({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}) == {}
    with pytest.raises(ValueError, match="AUV_FTC_DDS_TRANSPORT='tcp': one of udp, shm"):
        loopback_environment({"AUV_FTC_DDS_TRANSPORT": "tcp"})


def _threads(pid: int) -> set[str]:
    return {(t / "comm").read_text().strip() for t in Path(f"/proc/{pid}/task").iterdir()}


def _set_with_ros_defaults(domain: int, node: str, name: str, value: float) -> bool:
    """``ros2 param set --no-daemon`` as a fresh participant with ROS's own discovery and
    transports (LOCALHOST: shared memory and UDP), not the graph's profile.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    saved = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    ctx = rclpy.Context()
    try:
        rclpy.init(context=ctx, domain_id=domain)
    finally:
        if saved is None:
            del os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]
        else:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = saved
    client_node = executor = None
    try:
        client_node = rclpy.create_node("ros_defaults_client", context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(client_node)
        client = AsyncParameterClient(client_node, node)
        assert client.wait_for_services(timeout_sec=60.0), f"no parameter service of {node}"
        future = client.set_parameters([Parameter(name, value=value)])
        executor.spin_until_future_complete(future, timeout_sec=60.0)
        assert future.done(), f"{node} did not answer"
        return bool(future.result().results[0].successful)
    finally:
        if executor is not None:
            executor.shutdown()
        if client_node is not None:
            client_node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_a_local_graph_runs_on_loopback_udp_and_default_tools_reach_it(tmp_path):
    domain = fresh_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    out = tmp_path / "run"
    with long_sil_run(out, "--no-figures", env=env) as proc:
        deadline = time.monotonic() + 60
        while not (out / "pids.json").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        pids = json.loads((out / "pids.json").read_text())
        for node in GRAPH:
            threads = _threads(pids[node])
            # Fast DDS names its receive threads by transport and port (dds.udp.7410, dds.shm.N)
            assert any(t.startswith("dds.udp.") for t in threads), (node, threads)
            assert not any(t.startswith("dds.shm.") for t in threads), (node, threads)
        assert _set_with_ros_defaults(domain, "/actuator_channel", "failsafe.timeout", 0.7)
        wait_simulated(env, 1.0)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=180)
    assert proc.returncode == 130, err
    m = json.loads((out / "metrics.json").read_text())
    assert m["failsafe_without_command"] == 0
    log = (out / "logs" / "actuator_channel.log").read_text()
    assert "parameters changed: failsafe.timeout" in log
