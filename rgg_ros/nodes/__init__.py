"""ROS 2 glue of the planner: nodes translate messages, parameters and QoS; the logic lives in
plain modules (conversions, planning_session, plan_worker, ...) tested without a ROS graph."""
