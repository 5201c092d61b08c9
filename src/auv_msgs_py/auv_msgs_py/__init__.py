"""The contract every node imports, and the adapters to rclpy (docs/interfaces.md). It defines no
ROS message types: the graph uses the standard ones (nav_msgs, geometry_msgs, ...).

Two layers (docs/architecture.md): the bottom, plain Python that the numerical core shares
(``contract``: topics, types, QoS, label layouts, the run record's signals; ``params``: the
parameter tables and their checks; ``state``, ``frames``, ``timebase``, ``errors``,
``source_gate``), and the adapters, the only modules that make rclpy objects (``node_tools``,
``cdr``, ``convert``, ``pinned``).
"""
