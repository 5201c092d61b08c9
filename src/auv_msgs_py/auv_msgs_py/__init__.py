"""The topic and message contract of the auv-ftc node graph (see docs/interfaces.md).

``contract`` (topics, types, QoS) and ``convert`` (messages <-> numbers) import rclpy and the
message packages; ``timebase`` and ``frames`` are pure Python, shared with the numerical core so
that offline and ROS runs represent time and heading identically.
"""
