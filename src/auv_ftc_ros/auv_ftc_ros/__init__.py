"""auv-ftc: SIL testbed for fixed-time adaptive NN fault-tolerant control of underactuated AUVs.

``auv_ftc_ros.core`` is the ROS-free numerical core (numpy only); the CLI, scenario files and
analysis sit beside it.
"""
