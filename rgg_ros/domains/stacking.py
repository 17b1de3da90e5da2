"""Kuka block stacking (PyBullet) as a planning domain: ``kuka-stacking`` and ``kuka-stacking-conditional``.

Plans hold states only ((K, 39): joints, then per block position, quaternion and attached flag),
conditioned on the current state at knot 0. An episode is three consecutive 128-step plans, each
drawn from the state the previous one left (the reference protocol); the arm follows each plan by
position control to the planned joints, attaching a block while its planned flag is > 0.5. The
score is the reward (tower height gained, or correct pairs of the goal order) over 3, in percent.

CPU deviations from the reference model (dim 128, T 1000, every step planned): a temporal stride
of 4 (32 knots cover the 128 steps; the controller interpolates the joints between knots), width
64 at three levels and T 64, sampled with 8 DDIM steps. ``training_defaults`` and ``planner_defaults`` carry them;
docs/stacking.md gives what each costs and buys.
"""
from __future__ import annotations

import numpy as np

from rgg_ros.domains.base import (INVALID_INPUT, START, Domain, EpisodeTask, Execution, PlanningInputError,
                                  StateLayout)
from rgg_ros.domains.stacking_checks import KINDS, StackingCheckConfig, artifact_kinds, state_problem
from rgg_ros.tasks.families import STACKING as FAMILY
from rgg_ros.tasks.stacking_spec import (ENVS, N_BLOCKS, N_JOINTS, STATE_DIM, StackingConfig, attached_flags,
                                        stacking_score, state_names)

PLANS_PER_EPISODE = 3
PLAN_STEPS = 128              # control steps one plan covers (Diffuser's stacking horizon)
REFERENCE_EPISODES = 100
# CPU deviations (see the module docstring)
STRIDE = 4
# The first U-Net level must be wider than the 39-dim state: at width 32 every path through the
# network narrows the state to 32 channels, and a model trained 5,000 steps could not even copy a
# nearly clean plan (x0 error on block positions 0.16 at t = 1); 64 channels at three levels
# cost about what 32 at four did
UNET_DIM = 64
UNET_MULTS = (1, 2, 4)
DIFFUSION_STEPS = 64
DDIM_STEPS = 8
# A quaternion component the data barely moves (a lying block's x/y tilt) is not stretched to
# [-1, 1]: its normalizer range is at least this wide, so tilt noise is not learnt as signal
MIN_NORMALIZER_RANGE = 0.2
# RGG's stacking rows (paper): alpha, beta, lambda; Grad-CAM attribution on the mid block
RGG_SETTINGS = {"kuka-stacking": (0.02, 1.0, 0.3), "kuka-stacking-conditional": (0.5, 0.01, 0.003)}
# The paper's alpha is tuned for DDPM over its T = 1000 steps; our DDIM-8 over T = 64 pushes the
# plan 8.9 times less for the same alpha, so alpha is rescaled to the same total push
# (rgg_ros.diffusion.guide_push). "paper" keeps the paper's alpha as it is (a named option)
REFERENCE_TIMESTEPS = 1000
ALPHA_SCALINGS = ("push_matched", "paper")
RGG_METHODS = ("rgg", "rgg+")
CANDIDATES = 8                # plans drawn per call where a criterion chooses among them
GAP_RESTORATIONS = 5          # the paper's Monte-Carlo restorations for stacking
LABEL_PLAN_STARTS = (0, PLAN_STEPS, 2 * PLAN_STEPS)   # steps of an episode the evaluation plans from


class StackingDomain(Domain):
    family = FAMILY
    has_goal = False
    closed_loop = True
    default_episodes = REFERENCE_EPISODES
    plan_steps = PLAN_STEPS       # control steps per plan (the ROS planner seeds plan k of an episode as rgg eval)
    plans_per_episode = PLANS_PER_EPISODE   # a task read from joint_states is planned this often

    def __init__(self, env: str, checks: StackingCheckConfig = StackingCheckConfig()):
        if env not in ENVS:
            raise ValueError(f"unknown stacking env {env!r}; expected one of {', '.join(ENVS)}")
        self.env = env
        self.conditional = env.endswith("-conditional")
        # conditional stacking is guided by the goal-order objective J (``stacking_goal``)
        self.value_guided = self.has_task_value = self.conditional
        self.task = StackingConfig()
        self.checks = checks
        self.layout = StateLayout(observations=state_names())
        self._kin = None

    @property
    def control_dt(self) -> float:
        return self.task.substeps / 240.0

    @property
    def kinematics(self):
        if self._kin is None:
            from sim_bridge.envs.kuka_kinematics import KukaKinematics

            self._kin = KukaKinematics()
        return self._kin

    # ------------------------------------------------------------------ inputs and conditioning
    def check_start(self, start) -> np.ndarray:
        try:
            s = np.asarray(start, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError, OverflowError):
            raise PlanningInputError(f"start must be numbers, got {start!r:.80}", INVALID_INPUT) from None
        if s.size != STATE_DIM:
            raise PlanningInputError(f"start must have {STATE_DIM} values (7 joints, then per block x y z, "
                                     f"quaternion x y z w, attached), got {s.size}", INVALID_INPUT)
        if not np.all(np.isfinite(s)):
            i = int(np.argmax(~np.isfinite(s)))
            raise PlanningInputError(f"start {self.layout.observations[i]} is {s[i]}: the start contains NaN or inf: "
                                     f"{s.tolist()}", INVALID_INPUT)
        kin = self.kinematics
        q = s[:N_JOINTS]
        out = (q < kin.lower - self.checks.joint_margin) | (q > kin.upper + self.checks.joint_margin)
        if out.any():
            j = int(np.flatnonzero(out)[0])
            raise PlanningInputError(f"start joint_{j + 1} = {q[j]:.3f} rad is outside its limits "
                                     f"[{kin.lower[j]:.3f}, {kin.upper[j]:.3f}]", INVALID_INPUT)
        if (problem := state_problem(s, self.checks)) is not None:
            raise PlanningInputError(f"start {problem}", INVALID_INPUT)
        return s

    def condition_knots(self, knots: int) -> dict[str, int]:
        return {START: 0}   # the goal order of the conditional task guides (J); it is not inpainted

    def check_goal(self, goal) -> np.ndarray | None:
        """Conditional: the goal order, bottom block first (a permutation of 0..3)."""
        if not self.conditional:
            return super().check_goal(goal)
        if goal is None:
            raise PlanningInputError(f"{self.env} plans need the goal order (over ROS: label the observation "
                                     f"goal=<b0>,<b1>,<b2>,<b3>, bottom block first)", INVALID_INPUT)
        try:
            g = np.asarray(goal, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError, OverflowError):
            raise PlanningInputError(f"goal order must be numbers, got {goal!r:.80}", INVALID_INPUT) from None
        if g.size != N_BLOCKS or not np.all(np.isfinite(g)) or sorted(g.tolist()) != list(range(N_BLOCKS)):
            raise PlanningInputError(f"goal order must be a permutation of 0..{N_BLOCKS - 1} (bottom block first), "
                                     f"got {g.tolist()}", INVALID_INPUT)
        return g

    def task_value_function(self, normalizer):
        if not self.conditional:
            return None
        from rgg_ros.domains.stacking_goal import GoalPairValue

        return GoalPairValue(normalizer, self.task)

    def training_defaults(self) -> dict:
        return {"horizon": PLAN_STEPS, "stride": STRIDE, "dim": UNET_DIM, "dim_mults": UNET_MULTS,
                "n_timesteps": DIFFUSION_STEPS, "batch_size": 32}

    def planner_defaults(self, method: str | None = None, alpha_scaling: str = "push_matched"):
        """The stacking planner; ``alpha_scaling``: "push_matched" (the paper's alpha rescaled to
        the same total push under our sampler) or "paper" (its alpha as it is)."""
        from rgg_ros.diffusion.guide_push import push_matched_alpha
        from rgg_ros.planner_config import GuidanceConfig, PlannerConfig, SamplerConfig, SelectionConfig

        alpha, beta, lambda_ = RGG_SETTINGS[self.env]
        if alpha_scaling not in ALPHA_SCALINGS:
            raise ValueError(f"alpha_scaling {alpha_scaling!r}; expected one of {', '.join(ALPHA_SCALINGS)}")
        if alpha_scaling == "push_matched":
            alpha = push_matched_alpha(alpha, REFERENCE_TIMESTEPS, DIFFUSION_STEPS, DDIM_STEPS)
        guidance = GuidanceConfig(alpha=alpha, beta=beta, lambda_=lambda_, attribution="gradcam")
        # conditional: J guides every method and picks among candidates (unconditional: the methods' own counts)
        selection = SelectionConfig(n_samples=CANDIDATES if self.conditional else 0)
        return PlannerConfig(method=method or "diffuser", sampler=SamplerConfig("ddim", DDIM_STEPS),
                             guidance=guidance, selection=selection)

    def gap_config(self, reading: str | None = None):
        from rgg_ros.guidance.restoration_gap import GapConfig

        self._check_reading(reading)
        return GapConfig(n_samples=GAP_RESTORATIONS, dims="all", distance="whole")

    def fit_normalizer(self, windows, arrays: dict):
        """Limits over the data, each range widened to at least MIN_NORMALIZER_RANGE."""
        from rgg_ros.diffusion.normalizers import LimitsNormalizer

        obs = arrays["observations"]
        lo, hi = obs.min(axis=0).astype(np.float64), obs.max(axis=0).astype(np.float64)
        pad = np.maximum(MIN_NORMALIZER_RANGE - (hi - lo), 0.0) / 2
        return LimitsNormalizer(lo - pad, hi + pad)

    # ------------------------------------------------------------------ data
    def default_dataset(self) -> str:
        return "data/kuka-stacking.npz"   # one dataset serves both tasks (the tower order is recorded)

    @property
    def shipped_model(self) -> str:
        return "kuka-stacking"            # one model plans both tasks

    def read_dataset(self, path) -> tuple[dict, dict]:
        from sim_bridge.data.dataset_io import load_dataset
        from sim_bridge.data.stacking_datasets import SCHEMA

        return load_dataset(path, schema=SCHEMA)

    def training_windows(self, arrays: dict, model_cfg):
        """Strided state windows inside each demonstration (never across two)."""
        from rgg_ros.data.windows import WindowSampler

        return WindowSampler(arrays["observations"], arrays["infos/goal_order"], arrays["timeouts"],
                             model_cfg.knots, model_cfg.stride)

    def labelling_tasks(self, arrays: dict, n: int, rng: np.random.Generator) -> tuple[np.ndarray, None]:
        """Recorded states where the evaluation plans from (the starts of a demonstration's moves)."""
        starts = self.plan_start_rows(arrays["timeouts"])
        rows = starts[rng.integers(0, len(starts), n)]
        return arrays["observations"][rows].astype(np.float64), None

    @staticmethod
    def plan_start_rows(timeouts: np.ndarray) -> np.ndarray:
        ends = np.flatnonzero(timeouts) + 1
        firsts = np.concatenate([[0], ends[:-1]])
        return np.concatenate([firsts + s for s in LABEL_PLAN_STARTS])

    # ------------------------------------------------------------------ plans
    def artifact_kinds(self, states: np.ndarray) -> dict[str, np.ndarray]:
        """Each artifact kind's (K - 1,) transition flags of one plan (``stacking_checks``)."""
        links = self.kinematics.link_positions(states[:, :N_JOINTS])
        return artifact_kinds(states, links, self.kinematics.lower, self.kinematics.upper, self.checks)

    def infeasible_transitions(self, states: np.ndarray) -> np.ndarray:
        kinds = self.artifact_kinds(np.asarray(states, np.float64))
        return np.any(np.stack([kinds[k] for k in KINDS]), axis=0)

    def action_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint targets within the arm's limits, attach values in [0, 1] (held above 0.5)."""
        return (np.concatenate([self.kinematics.lower, np.zeros(N_BLOCKS)]),
                np.concatenate([self.kinematics.upper, np.ones(N_BLOCKS)]))

    def execution(self, states: np.ndarray, stride: int, actions: np.ndarray | None = None) -> Execution:
        """Per-step joint targets (linear between knots) and attach values (the next knot's)."""
        k = len(states)
        steps = (k - 1) * stride
        t = np.arange(steps + 1) / stride
        lo = np.minimum(np.floor(t).astype(int), k - 2)
        w = (t - lo)[:, None]
        waypoints = (1 - w) * states[lo] + w * states[lo + 1]
        # the attach flag switches at the knot that shows it, never between (a half-held block)
        nxt = np.minimum(np.ceil(t).astype(int), k - 1)
        flags = attached_flags(states[nxt])
        actions = np.concatenate([waypoints[1:, :N_JOINTS], flags[1:]], axis=-1)
        return Execution(waypoints=waypoints, actions=actions)

    # ------------------------------------------------------------------ evaluation protocol
    def episode_tasks(self, seed: int, episodes: int, multi_task: bool = False) -> list[EpisodeTask]:
        sim = self.open_simulator()
        try:
            tasks = []
            for i in range(episodes):
                start = sim.reset_episode(seed + i)
                goal = sim.env.goal_order.astype(np.float64) if self.conditional else None
                tasks.append(EpisodeTask(i, seed + i, start, goal))
            return tasks
        finally:
            sim.close()

    def open_simulator(self, multi_task: bool = False):
        from sim_bridge.stacking_stepper import StackingStepper   # PyBullet: only when episodes run

        return StackingStepper(self.task)

    def run_closed_loop(self, planner, tasks: list[EpisodeTask], seed: int, progress=None,
                        max_steps: int | None = None) -> list[dict]:
        from rgg_ros.domains.plan_sequence import run_plan_sequence

        sims = [self.open_simulator() for _ in tasks]
        try:
            logs = run_plan_sequence(planner, sims, tasks, seed, PLANS_PER_EPISODE, PLAN_STEPS,
                                     self.artifact_kinds, max_steps=max_steps, progress=progress)
        finally:
            for sim in sims:
                sim.close()
        return [self._record(log, task) for log, task in zip(logs, tasks)]

    def _record(self, log, task: EpisodeTask) -> dict:
        reward = log.reward if not self.conditional else log.order_reward
        rec = {"return": float(reward), "score": stacking_score(reward), "tower_height": log.reward,
               "steps": log.steps, "refused": log.refused,
               "artifact": bool(any(log.kinds[k] for k in KINDS)),
               "plan_ms": float(np.median(log.plan_ms)) if log.plan_ms else None}
        if self.conditional:
            rec["correct_pairs"] = log.order_reward
        rec.update({k: bool(log.kinds[k]) for k in KINDS})
        return rec

    def normalized_score(self, episode_return: float) -> float:
        return stacking_score(episode_return)

    def close(self) -> None:
        if self._kin is not None:
            self._kin.close()
            self._kin = None
