"""Headless simulators, expert controllers and offline data collection. No torch, no rclpy here."""
