"""What runs nodes from a program rather than being one: the launcher (nodes as child processes),
the closed loop of ``rgg demo``, the bag recorder, the node benchmark, and the helpers that spin
and wait on a ROS graph from inside a program (``ros_context``, ``ros_waits``)."""
