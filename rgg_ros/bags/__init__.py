"""Reading back what `rgg demo` records (rosbags only: no rclpy, no torch)."""
