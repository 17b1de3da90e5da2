"""ROS 2 glue of the simulation bridge (the only part of sim_bridge that imports rclpy)."""
