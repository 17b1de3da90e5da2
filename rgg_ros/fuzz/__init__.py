"""``rgg bench fuzz``: seeded bad-but-legal inputs against planner_node and sim_bridge_node in their
own processes, each answer judged (``run`` starts the nodes and runs the cases; ``cases`` draws
them per task family; ``maze_fuzzer`` is the Maze2D client and what every fuzzer shares;
``closed_loop_fuzzer`` the joint-space one). Above ``rgg_ros.harness``, whose launcher it uses."""
