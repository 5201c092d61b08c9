"""auv-ftc: SIL testbed for fixed-time adaptive NN fault-tolerant control of underactuated AUVs.

One folder per layer, bottom to top (docs/architecture.md, held by test/test_layout.py):
``core/`` the ROS-free numerical core (numpy only); ``builders/`` what the nodes build with
(scenarios, parameter tables, plug-ins, the offline builder, bags); ``nodes/`` the rclpy nodes;
``apps/`` the applications (CLI, launcher, campaigns, analysis, benchmarks). ``api`` is the public
controller API a plug-in imports (docs/your-controller.md).
"""
