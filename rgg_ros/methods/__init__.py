"""Planning methods: what each one needs and how it picks a plan.

``registry.METHODS`` names every method and what it needs (gap predictor, value function,
dataset); each method's module builds its guide and selection rule from a ``MethodContext``. The
factory that assembles a planner from a bundle lives a floor above, in ``rgg_ros.planner_factory``.
Pure python/torch: no ROS here.
"""
