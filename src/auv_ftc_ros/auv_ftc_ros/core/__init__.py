"""ROS-free numerical core: actuator chain, controllers, trajectories, closed loop, metrics.

numpy only, never rclpy; every paper equation lives in exactly one module here, cited by number.
"""
