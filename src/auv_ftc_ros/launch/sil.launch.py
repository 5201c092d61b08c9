"""Bring up the four auv-ftc nodes on a ROS 2 install: ``ros2 launch auv_ftc_ros sil.launch.py``.

Arguments: ``params_file`` (default: the packaged paper scenario), ``mode`` (lockstep |
realtime), ``namespace`` (default none: nodes ``/plant`` ..., topics ``/auv/...``; with
``namespace:=auv1`` the nodes are ``/auv1/plant`` ..., the topics ``/auv1/auv/...`` and the
simulated clock ``/auv1/clock``, so two vehicles can share a domain) and ``local`` (default
true: the graph on this host over loopback UDP, as ``auv-ftc sil`` runs it, so that a ``ros2
param set`` joining the domain stalls nothing: auv_msgs_py/transport.py; false: discovery and
transport as the environment says, e.g. to reach other machines). In ``mode:=realtime`` the four
nodes of the sample path ask for real-time scheduling (``realtime.*``: SCHED_FIFO, locked
memory; docs/running.md) unless the params file says otherwise. The plant starts by itself
once the graph is connected (``autostart``). Faults scheduled in the params file act at their
start times; inject others live with ``ros2 param set /actuator_channel fault.u.loe 0.5`` and
``... fault.u.start 0.0``. Record with ``ros2 bag record -a``. (``auv-ftc sil`` does the same
without ROS tooling.)
"""

import os

from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from auv_msgs_py.realtime import DEFAULT_PRIORITIES
from auv_msgs_py.transport import loopback_environment
from auv_msgs_py.yaml_io import load_file
from launch import LaunchDescription

NODES = (
    ("auv_plant_sim", "plant"),
    ("auv_ftc_ros", "reference"),
    ("auv_ftc_ros", "actuator_channel"),
    ("auv_ftc_ros", "controller"),
)


def _flatten(tree, prefix=""):
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _nodes(context):
    path = LaunchConfiguration("params_file").perform(context)
    mode = LaunchConfiguration("mode").perform(context)
    ns = LaunchConfiguration("namespace").perform(context).strip("/")
    local = LaunchConfiguration("local").perform(context).lower() in ("true", "1", "yes")
    env = (
        {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", **loopback_environment(os.environ)}
        if local
        else {}
    )
    # the project's one YAML reader: 1e-3 is a float, a key given twice is refused
    doc = load_file(path) or {}
    shared = _flatten((doc.get("/**") or {}).get("ros__parameters") or {})
    nodes = []
    for package, name in NODES:
        # the file's sections are keyed by node name; hand each node its values directly, so
        # they reach it under any namespace (rcl matches sections by fully qualified name)
        own = _flatten((doc.get(name) or {}).get("ros__parameters") or {})
        params = {**shared, **own, "use_sim_time": True}
        if name == "plant":
            params.update(mode=mode, autostart=True)
        if mode == "realtime" and name in DEFAULT_PRIORITIES:
            params.setdefault("realtime.enabled", True)  # as auv-ftc sil --mode realtime asks
        nodes.append(
            Node(
                package=package,
                executable=name,
                name=name,
                namespace=ns,
                parameters=[params],
                remappings=[("/clock", f"/{ns}/clock")] if ns else [],
                output="screen",
                additional_env=env,
            )
        )
    return nodes


def generate_launch_description():
    default = PathJoinSubstitution([FindPackageShare("auv_ftc_ros"), "config", "paper.yaml"])
    return LaunchDescription(
        [
            DeclareLaunchArgument("params_file", default_value=default),
            DeclareLaunchArgument("mode", default_value="lockstep"),
            DeclareLaunchArgument("namespace", default_value=""),
            DeclareLaunchArgument("local", default_value="true"),
            OpaqueFunction(function=_nodes),
        ]
    )
