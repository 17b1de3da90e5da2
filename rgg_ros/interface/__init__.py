"""The public ROS interface of rgg_ros: topic and service names, QoS and message conversions.

The simulator bridge and outside tools depend on this package only, never on the planner node's
internals: ``topics`` (plain data, no rclpy), ``qos`` (rclpy QoS profiles), ``messages`` (plans,
attributions and diagnostics to and from ROS messages).
"""
