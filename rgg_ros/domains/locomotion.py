"""MuJoCo locomotion (Hopper, Walker2d, HalfCheetah; D4RL-style datasets) as a planning domain.

Plans hold actions and observations ((K, A + O), actions first, as Diffuser's). There is no goal:
the start state is inpainted at knot 0 only and a value function J says which plans are good (the
reference planner is value-guided). A transition is infeasible when the simulator, put in the
planned state and driven by the planned action, lands farther from the planned next state than a
threshold measured on the dataset (``rgg_ros.domains.dynamics_check``). Episodes are closed loop:
plan at every control step, execute the first planned action (receding horizon), up to 1,000 steps;
a fall ends an episode early. Seeds 0-14 are the reference evaluation; the score is D4RL's
normalized return.
"""
from __future__ import annotations

import numpy as np

from rgg_ros.domains.base import (INVALID_INPUT, START, Domain, EpisodeTask, Execution, PlanningInputError,
                                  StateLayout)
from rgg_ros.domains.dynamics_check import (DynamicsScale, OneStepSimulator, dynamic_error,
                                            measure_dynamics_scale, plan_dynamic_errors)
from rgg_ros.domains.receding_horizon import run_receding_horizon
from rgg_ros.tasks.locomotion_spec import EPISODE_STEPS, robot_of
from rgg_ros.tasks.families import LOCOMOTION as FAMILY

REFERENCE_EPISODES = 15     # seeds 0-14

_LEGS = ("thigh", "leg", "foot")
_CHEETAH = ("bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot")
# gymnasium v5: observation = qpos without the root's x, then qvel; actions are joint torques
JOINTS = {"hopper": _LEGS, "walker2d": _LEGS + tuple(f"{j}_left" for j in _LEGS), "halfcheetah": _CHEETAH}
# The joints' ranges in gymnasium v5's models (radians; MuJoCo's jnt_range). MuJoCo's limits are
# soft: the D4RL data go up to 0.75 rad beyond them (Walker2d's feet), so a start state is refused
# only beyond JOINT_LIMIT_MARGIN, where no body of these models gets.
_LEG_RANGES = {"thigh": (-2.618, 0.0), "leg": (-2.618, 0.0), "foot": (-0.785, 0.785)}
JOINT_RANGES = {"hopper": _LEG_RANGES, "walker2d": {**_LEG_RANGES, **{f"{j}_left": r for j, r in _LEG_RANGES.items()}},
                "halfcheetah": {"bthigh": (-0.52, 1.05), "bshin": (-0.785, 0.785), "bfoot": (-0.4, 0.785),
                                "fthigh": (-1.0, 0.7), "fshin": (-1.2, 0.87), "ffoot": (-0.5, 0.5)}}
JOINT_LIMIT_MARGIN = 1.0
# The lowest root_z (the torso's height coordinate) a body can have: the torso lying on the floor,
# its centre one capsule radius up (0.05 m; HalfCheetah's slide joint starts 0.7 m up, radius 0.046).
# Below it the torso is inside the floor: an all-zero state is one.
MIN_ROOT_Z = {"hopper": 0.05, "walker2d": 0.05, "halfcheetah": 0.046 - 0.7}


def layout_of(robot: str) -> StateLayout:
    joints = JOINTS[robot]
    positions = ("root_z", "root_angle", *joints)
    velocities = ("root_vx", "root_vz", "root_vangle", *(f"{j}_vel" for j in joints))
    return StateLayout(observations=positions + velocities, actions=tuple(f"{j}_torque" for j in joints))


# Diffuser's locomotion planning settings (its config): the guide scale and t_stopgrad of value
# guidance, per robot and where a dataset differs, and the model each robot plans with
GUIDE = {"hopper": (0.1, 2), "walker2d": (0.1, 2), "halfcheetah": (0.001, 4)}
GUIDE_BY_DATASET = {"hopper-medium-expert": (1e-4, 4)}
MODEL = {"hopper": {"horizon": 32, "dim_mults": (1, 2, 4, 8)},
         "walker2d": {"horizon": 32, "dim_mults": (1, 2, 4, 8)},
         "halfcheetah": {"horizon": 4, "dim_mults": (1, 4, 8)}}
DIFFUSION_STEPS = 20        # T
REFERENCE_BATCH = 32        # Diffuser's locomotion training batch
# RGG's official settings per dataset: guide scale, t_stopgrad, beta, RGG+'s attribution and lambda.
# The official code's "deeplift" is captum's DeepLift, which has no rule for Mish: gradient x input
# ("deeplift_captum"; the rescale rule is "deeplift"). RGG+ takes the official code's first-order
# TV gradient; with saliency that gradient is zero (captum's saliency map carries no graph), so
# there RGG+ guides as RGG and differs by its pick (G + lambda TV) alone, as the official code does;
# tv_mode "exact" (or its finite differences) follows the saliency TV's gradient (a named option).
RGG_SETTINGS = {
    "hopper-medium": (0.1, 2, 1.0, "saliency", 0.1),
    "hopper-medium-replay": (0.1, 2, 10.0, "deeplift_captum", 1.0),
    "hopper-medium-expert": (0.1, 4, 1.0, "deeplift_captum", 0.001),
    "walker2d-medium": (0.01, 2, 10.0, "deeplift_captum", 1.0),
    "walker2d-medium-replay": (0.1, 2, 0.1, "saliency", 0.001),
    "walker2d-medium-expert": (0.01, 2, 1.0, "deeplift_captum", 1.0),
    "halfcheetah-medium": (0.1, 2, 1.0, "deeplift_captum", 1.0),
    "halfcheetah-medium-replay": (0.01, 2, 10.0, "deeplift_captum", 0.01),
    "halfcheetah-medium-expert": (0.01, 4, 10.0, "saliency", 1.0),
}
RGG_METHODS = ("rgg", "rgg+")
# A deviation, measured (docs/locomotion-planning.md): with our shortly trained J the reference guide
# scale wrecks walker2d-medium-replay's plans (Diffuser 3.8, RGG 4.8 over 15 episodes; at 0.01:
# 28.3 and 27.4) and costs walker2d-medium-expert's Diffuser 8.8 points (24.6 against 33.4), so
# every method there guides at this scale unless told otherwise
MEASURED_GUIDE_SCALE = {"walker2d-medium-replay": 0.01, "walker2d-medium-expert": 0.01}
# CPU deviations from the reference (64 candidates, DDPM over all 20 steps); docs/locomotion-planning.md
CPU_CANDIDATES = 8
CPU_DDIM_STEPS = 5
# Diffuser's gradient steps before each denoising step
REFERENCE_GUIDE_STEPS = 2
# A latency deviation, measured (docs/locomotion-planning.md, "Latency per control step"): at the
# reference guidance these datasets miss the control-step targets (Diffuser <= 100 ms, RGG+ <= 250 ms
# on 2 cores), so the two methods with a target guide once per denoising step at twice the scale (the
# same first-order push at half the guide gradients; Diffuser's score over 30 episodes unchanged).
# RGG, with no target, keeps two guide steps: one costs it 10 points there.
LATENCY_BOUND = ("hopper-medium",)
# the methods whose control step has a latency target
LATENCY_TARGETS = ("diffuser", "rgg+")
# A Gaussian-normalized state this many dataset deviations out is no state the model has seen
MAX_NORMALIZED_INPUT = 20.0
# The restoration gap of a locomotion plan, read as the official code labels it
# (compute_restoration_gaps): perturb to t_hat 0.9, restore by the value-guided pipeline (DDPM,
# every step, J's guidance acting on the restored plan), and take the minimum over 64 restorations
# of the squared normalized distance over the observations of the whole plan.
OFFICIAL_GAP = {"n_samples": 64, "sampler": "ddpm", "n_steps": None, "reduction": "min_sq", "dims": "all",
                "distance": "whole", "include_actions": False, "restore_guide": "planner"}
# A named deviation, the reading before (and the one gap-rank measures at planning time, where 64
# guided DDPM restorations per candidate cost seconds): 16 unguided DDIM-8 restorations, the mean
# L2 over every dimension, actions included (docs/locomotion-planning.md gives both readings' AUROC)
FAST_GAP = {"n_samples": 16, "sampler": "ddim", "n_steps": 8, "reduction": "mean_l2", "dims": "all",
            "distance": "whole", "include_actions": True, "restore_guide": "none"}
GAP_READINGS = {"official": OFFICIAL_GAP, "fast": FAST_GAP}


class LocomotionDomain(Domain):
    family = FAMILY
    has_goal = False
    value_guided = True
    closed_loop = True
    default_episodes = REFERENCE_EPISODES
    max_normalized_input = MAX_NORMALIZED_INPUT

    def __init__(self, env: str, dynamics: DynamicsScale | None = None):
        """``dynamics``: the check's scale; measured on the default dataset when first needed."""
        self._bind(env, robot_of(env), layout_of(robot_of(env)), dynamics)

    def _bind(self, env: str, body: str, layout: StateLayout, dynamics: DynamicsScale | None) -> None:
        """Bind the domain to ``env``, planning ``body`` (a spec of ``rgg_ros.tasks.mujoco_specs``)."""
        from rgg_ros.tasks.mujoco_specs import mujoco_spec

        self.env = env
        self.robot = body
        self.spec = mujoco_spec(body)
        self.layout = layout
        self._dynamics = dynamics
        self._dynamics_measured = dynamics is not None
        self._check_sim: OneStepSimulator | None = None

    @property
    def control_dt(self) -> float:
        """Simulated seconds per control step (the planned knots are one step apart)."""
        return self.spec.control_dt

    # ------------------------------------------------------------------ inputs and conditioning
    def check_start(self, start) -> np.ndarray:
        s = self._state_numbers(start)
        self._check_body(s)
        return s

    def _state_numbers(self, start) -> np.ndarray:
        """``start`` as finite numbers, one per observation; PlanningInputError naming what is wrong."""
        try:
            s = np.asarray(start, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError, OverflowError):
            raise PlanningInputError(f"start must be numbers, got {start!r:.80}", INVALID_INPUT) from None
        if s.size != self.layout.observation_dim:
            raise PlanningInputError(f"start must have {self.layout.observation_dim} values "
                                     f"({', '.join(self.layout.observations)}), got {s.size}", INVALID_INPUT)
        if not np.all(np.isfinite(s)):
            i = int(np.argmax(~np.isfinite(s)))
            raise PlanningInputError(f"start {self.layout.observations[i]} is {s[i]}: the start contains NaN or inf: "
                                     f"{s.tolist()}", INVALID_INPUT)
        return s

    def _check_body(self, s: np.ndarray) -> None:
        """PlanningInputError for a state no body of this robot can be in (torso in the floor, a
        joint far past its limits)."""
        names = self.layout.observations
        z, floor = s[names.index("root_z")], MIN_ROOT_Z[self.robot]
        if z < floor:
            raise PlanningInputError(f"start root_z = {z:.3f} m puts the torso inside the floor (lying on it, "
                                     f"root_z is {floor:.3f} m)", INVALID_INPUT)
        for joint, (lo, hi) in JOINT_RANGES[self.robot].items():
            q = s[names.index(joint)]
            if not lo - JOINT_LIMIT_MARGIN <= q <= hi + JOINT_LIMIT_MARGIN:
                raise PlanningInputError(f"start {joint} = {q:.3f} rad is outside its limits [{lo:.3f}, {hi:.3f}] "
                                         f"(by more than the {JOINT_LIMIT_MARGIN:g} rad soft limits allow)",
                                         INVALID_INPUT)

    def condition_knots(self, knots: int) -> dict[str, int]:
        return {START: 0}

    def planner_defaults(self, method: str | None = None, latency_bound: bool | None = None):
        """Value-guided Diffuser's settings; for ``rgg`` / ``rgg+`` RGG's own row of this dataset.
        ``latency_bound``: the latency deviations of LATENCY_BOUND (default: for the datasets in it;
        False gives the reference guidance there)."""
        from rgg_ros.planner_config import GuidanceConfig, PlannerConfig, SamplerConfig, SelectionConfig

        scale, t_stopgrad, beta, attribution, lambda_ = RGG_SETTINGS[self.env]
        if method not in RGG_METHODS:
            scale, t_stopgrad = GUIDE_BY_DATASET.get(self.env, GUIDE[self.robot])
        scale = MEASURED_GUIDE_SCALE.get(self.env, scale)
        guide_steps = REFERENCE_GUIDE_STEPS
        if latency_bound is None:
            latency_bound = self.env in LATENCY_BOUND
        if latency_bound and (method or "diffuser") in LATENCY_TARGETS:
            scale, guide_steps = scale * REFERENCE_GUIDE_STEPS, 1
        return PlannerConfig(method=method or "diffuser", sampler=SamplerConfig("ddim", CPU_DDIM_STEPS),
                             guidance=GuidanceConfig(alpha=scale, t_stopgrad=t_stopgrad, beta=beta, lambda_=lambda_,
                                                     attribution=attribution, tv_mode="first_order",
                                                     n_guide_steps=guide_steps),
                             selection=SelectionConfig(n_samples=CPU_CANDIDATES))

    gap_readings = tuple(GAP_READINGS)

    def gap_config(self, reading: str | None = None):
        from rgg_ros.guidance.restoration_gap import GapConfig

        return GapConfig(**GAP_READINGS[self._check_reading(reading)])

    def ranking_gap_config(self):
        return self.gap_config("fast")

    def training_defaults(self) -> dict:
        """The model ``rgg train diffuser`` builds for this env unless told otherwise."""
        # Gaussian-normalized data is not bounded by [-1, 1], so x0 is not clipped (Diffuser's choice)
        return {**MODEL[self.robot], "stride": 1, "n_timesteps": DIFFUSION_STEPS, "plan_actions": True,
                "clip_denoised": False, "batch_size": REFERENCE_BATCH}

    # ------------------------------------------------------------------ data
    def read_dataset(self, path) -> tuple[dict, dict]:
        from sim_bridge.data.locomotion_datasets import load_locomotion_dataset

        return load_locomotion_dataset(path)

    def training_windows(self, arrays: dict, model_cfg):
        """[action, observation] windows of the model's horizon inside episodes (stride 1)."""
        from rgg_ros.data.transition_windows import TransitionWindows

        if model_cfg.stride != 1:
            raise ValueError(f"a model that plans actions plans every step (stride 1), got stride {model_cfg.stride}")
        windows = TransitionWindows(arrays, model_cfg.knots)
        if windows.action_dim != model_cfg.action_dim or windows.transitions.shape[1] != model_cfg.transition_dim:
            raise ValueError(f"dataset has {windows.action_dim} actions and "
                             f"{windows.transitions.shape[1] - windows.action_dim} observations, the model "
                             f"{model_cfg.action_dim} and {model_cfg.observation_dim}")
        return windows

    def fit_normalizer(self, windows, arrays: dict):
        """Gaussian over the transitions (Diffuser's locomotion choice: the data is unbounded)."""
        from rgg_ros.diffusion.normalizers import GaussianNormalizer

        return GaussianNormalizer.fit(windows.transitions)

    def labelling_tasks(self, arrays: dict, n: int, rng: np.random.Generator) -> tuple[np.ndarray, None]:
        """Random recorded states as starts (RGG's labels: value-guided plans from dataset states)."""
        obs = arrays["observations"]
        return obs[rng.integers(0, len(obs), n)].astype(np.float64), None

    @property
    def dynamics(self) -> DynamicsScale | None:
        """The check's scale, measured once on the default dataset; None without one."""
        if not self._dynamics_measured:
            self._dynamics_measured = True
            try:
                arrays = self.load_dataset(self.default_dataset())
            except (FileNotFoundError, ValueError):
                return None
            self._dynamics = measure_dynamics_scale(self.check_simulator(), arrays)
        return self._dynamics

    def check_simulator(self) -> OneStepSimulator:
        if self._check_sim is None:
            self._check_sim = OneStepSimulator(self.robot)
        return self._check_sim

    # ------------------------------------------------------------------ plans
    def plan_dynamic_errors(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray | None:
        """(K - 1,) dynamic errors of a plan's transitions; None without a dataset to scale them."""
        scale = self.dynamics
        if scale is None:
            return None
        return plan_dynamic_errors(self.check_simulator(), states, actions, scale.std)

    def transition_errors(self, states: np.ndarray, actions: np.ndarray | None) -> np.ndarray | None:
        return None if actions is None else self.plan_dynamic_errors(states, actions)

    def infeasible_transitions(self, states: np.ndarray, actions: np.ndarray | None = None) -> np.ndarray | None:
        if actions is None:
            raise ValueError(f"{self.env}: the dynamic feasibility check needs the planned actions")
        errors = self.plan_dynamic_errors(states, actions)
        return None if errors is None else errors > self.dynamics.threshold

    def check_plan(self, states: np.ndarray, actions: np.ndarray | None) -> np.ndarray | None:
        return self.infeasible_transitions(states, actions)

    def judge_plan(self, states: np.ndarray, actions: np.ndarray | None) -> tuple[np.ndarray | None, np.ndarray | None]:
        errors = self.transition_errors(states, actions)     # the flags are these errors, thresholded
        return (None, None) if errors is None else (errors > self.dynamics.threshold, errors)

    def action_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Every actuator's ctrlrange (gymnasium's action_space of the v5 model)."""
        ones = np.ones(self.spec.action_dim)
        return -self.spec.action_limit * ones, self.spec.action_limit * ones

    def execution(self, states: np.ndarray, stride: int, actions: np.ndarray | None = None) -> Execution:
        if actions is None:
            raise ValueError(f"{self.env}: plans must hold actions (a model trained with action_dim "
                             f"{self.spec.action_dim})")
        return Execution(waypoints=states, actions=actions)  # the first action is executed

    # ------------------------------------------------------------------ evaluation protocol
    def episode_tasks(self, seed: int, episodes: int, multi_task: bool = False) -> list[EpisodeTask]:
        sim = self.open_simulator(multi_task)
        try:
            return [EpisodeTask(i, seed + i, sim.reset(seed + i), None) for i in range(episodes)]
        finally:
            sim.close()

    def open_simulator(self, multi_task: bool = False):
        from sim_bridge.envs.locomotion import LocomotionEnv # MuJoCo: only when episodes are run

        return LocomotionEnv(self.robot)

    def run_closed_loop(self, planner, tasks: list[EpisodeTask], seed: int, progress=None,
                        max_steps: int = EPISODE_STEPS) -> list[dict]:
        scale = self.dynamics
        if scale is None:
            raise FileNotFoundError(f"{self.default_dataset()}: the dataset the dynamic check is scaled on is "
                                    f"missing; make it with `rgg data {self.env}`")
        sims = [self.open_simulator() for _ in tasks]
        try:
            logs = run_receding_horizon(planner, sims, tasks, seed, max_steps,
                                        lambda reached, planned: dynamic_error(reached, planned, scale.std),
                                        progress)
        finally:
            for sim in sims:
                sim.close()
        return [self._record(log) for log in logs]

    def _record(self, log) -> dict:
        return {"return": log.episode_return, "score": self.normalized_score(log.episode_return),
                "steps": log.steps, "fell": log.fell, "refused": log.refused,
                "dynamic_error": float(np.mean(log.dynamic_errors)) if log.dynamic_errors else None,
                "infeasible_plan_rate": (log.infeasible_plans / log.checked_plans) if log.checked_plans else None,
                "clipped_plan_rate": log.clipped_plans / log.steps if log.steps else None,
                "mean_value": float(np.mean(log.values)) if log.values else None,
                "plan_ms": float(np.median(log.plan_ms)) if log.plan_ms else None}

    def normalized_score(self, episode_return: float) -> float:
        if self.score_reference is None:
            return self.spec.normalized(episode_return)   # the spec's (D4RL's), with its finiteness check
        return self.reference_normalized(episode_return)

    def table_references(self) -> tuple[float, float, str]:
        return self.spec.random_return, self.spec.expert_return, f"D4RL's reference returns of {self.robot}"

    def scale_dynamics_on(self, path) -> None:
        """Measure the dynamic check's scale on the dataset at ``path`` instead of the default one
        (a command told which dataset this env's data is)."""
        self._dynamics = measure_dynamics_scale(self.check_simulator(), self.load_dataset(path))
        self._dynamics_measured = True

    def close(self) -> None:
        if self._check_sim is not None:
            self._check_sim.close()
            self._check_sim = None
