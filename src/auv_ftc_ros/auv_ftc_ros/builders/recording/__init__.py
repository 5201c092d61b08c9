"""Recording runs to rosbag2 (MCAP) and reading them back."""
