"""Bring up the four auv-ftc nodes on a ROS 2 install: ``ros2 launch auv_ftc_ros sil.launch.py``.

Arguments: ``params_file`` (default: the packaged paper scenario) and ``mode`` (lockstep |
realtime). The plant starts by itself once the graph is connected (``autostart``). Faults
scheduled in the params file act at their start times; inject others live with
``ros2 param set /actuator_channel fault.u.loe 0.5`` and ``... fault.u.enabled true``.
Record with ``ros2 bag record -a``. (``auv-ftc sil`` does the same without ROS tooling.)
"""

from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription


def generate_launch_description():
    params = LaunchConfiguration("params_file")
    mode = LaunchConfiguration("mode")
    default = PathJoinSubstitution([FindPackageShare("auv_ftc_ros"), "config", "paper.yaml"])
    sim_time = {"use_sim_time": True}

    def node(package, executable, extra=None):
        return Node(
            package=package,
            executable=executable,
            name=executable,
            parameters=[params, sim_time, *(extra or [])],
            output="screen",
        )

    return LaunchDescription(
        [
            DeclareLaunchArgument("params_file", default_value=default),
            DeclareLaunchArgument("mode", default_value="lockstep"),
            node("auv_plant_sim", "plant", [{"mode": mode, "autostart": True}]),
            node("auv_ftc_ros", "reference"),
            node("auv_ftc_ros", "actuator_channel"),
            node("auv_ftc_ros", "controller"),
        ]
    )
