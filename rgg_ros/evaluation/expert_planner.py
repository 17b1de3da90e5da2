"""The expert as a planner: the shortest-path controller's own noise-free trajectory, strided.

Followed by the same Diffuser controller as a model's plan, it is the ceiling a perfect plan of
the same shape reaches under the paper's protocol.
"""
from __future__ import annotations

import numpy as np

from rgg_ros.domains import domain_for
from rgg_ros.planner import Plan, PlanningInputError
from rgg_ros.planner_config import PlannerConfig
from rgg_ros.tasks.waypoint_tracking import controller_actions, interpolate_waypoints
from sim_bridge.controllers.expert import ExpertConfig, ShortestPathExpert
from sim_bridge.envs.maze2d import Maze2DEnv


class ExpertPlanner:
    method = "expert"
    guide = None
    gap_bundle_id = None
    n_samples = 1
    gap_threshold = None
    planner_config = PlannerConfig(method="diffuser")   # no candidates, no replanning

    def __init__(self, env_name: str, horizon: int, stride: int):
        self.domain = domain_for(env_name)
        self.env = Maze2DEnv(env_name)
        self.geometry = self.env.geometry
        self.horizon, self.stride = horizon, stride
        self.expert = ShortestPathExpert(self.geometry, ExpertConfig(action_noise=0.0))
        self.bundle_id = "expert"

    def plan_batch(self, starts, goals, seed: int = 0, n_samples: int = 1, keep_candidates: bool = False):
        plans = []
        for start, goal in zip(np.atleast_2d(starts), np.atleast_2d(goals)):
            if self.geometry.in_wall(np.asarray(start)[:2], radius=0.0):
                raise PlanningInputError(f"start {start[:2]} is inside a wall")
            obs = self.env.reset(start=np.asarray(start, dtype=np.float64), goal=goal)
            states = [obs]
            for _ in range(self.horizon - 1):
                obs = self.env.step(self.expert.act(obs, self.env.goal)).observation
                states.append(obs)
            knots = np.array(states)[:: self.stride]
            knots[-1] = np.concatenate([np.asarray(goal)[:2], [0.0, 0.0]])  # same goal condition
            wp = interpolate_waypoints(knots, self.stride)
            plans.append(Plan(states=knots, waypoints=wp, actions=controller_actions(wp),
                              stride=self.stride, method="expert",
                              infeasible=self.geometry.plan_crossings(knots),
                              timings={"per_plan_ms": 0.0}))
        return plans
