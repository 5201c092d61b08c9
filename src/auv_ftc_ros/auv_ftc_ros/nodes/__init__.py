"""Thin rclpy nodes: they translate messages and parameters into calls on the core."""
