"""auv-ftc: SIL testbed for fixed-time adaptive NN fault-tolerant control of underactuated AUVs.

``core/`` is the ROS-free numerical core (numpy only); ``nodes/`` the rclpy nodes; the builders
they use (``api``, ``plugins``, ``scenario``, ``node_params``, ``offline``, ``recording/``) and the
applications (``cli``, ``launcher/``, ``campaign/``, ``analysis/``, ``benchmarks``) are the other
two layers (docs/architecture.md, held by test/test_layout.py).
"""
