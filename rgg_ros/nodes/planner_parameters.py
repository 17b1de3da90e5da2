"""planner_node's parameters: defaults, descriptions, when they apply, and how each is checked.

Plain python (no rclpy), so the checks are unit-tested without a node. Configure-time
parameters choose and load the planner; the node refuses to change them while configured
(deactivate and clean up first), rather than accept a value it would silently not use.
Per-plan parameters are read for every plan and may change while active.

Types are checked here too, not by rclpy: the node declares its parameters dynamically typed,
so a value of another type reaches ``refusal`` (at start-up and at runtime alike) and is refused
with our reason, and an integer where a double is expected (``-p alpha:=1``) is accepted as that
double (``coerce``) instead of ending the node.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Callable

from rgg_ros.device import DEFAULT_DEVICE, DEVICE_NAMES, device_problem
from rgg_ros.methods.registry import SERVED
from rgg_ros.planner_config import (ATTRIBUTIONS, DEFAULT_INFERENCE, INFERENCE_MODES, MAX_RESTORATIONS, MAX_SAMPLES,
                                    MAX_REPLANS, ON_REJECTION, PICKS, PRESETS, SAMPLERS, TV_MODES, PlannerConfig,
                                    preset_config)
from rgg_ros.interface.topics import clip
from rgg_ros.nodes.planning_session import RuntimeSettings

DEFAULT_BUNDLE = "maze2d-large"
DEFAULT_FRAME = "map"
DEFAULT_BASE_FRAME = "base_link"
DEFAULT_TRANSFORM_TOLERANCE_S = 0.1   # Nav2's planner_server default
ON_STALE_START = ("refuse", "warn")
# Where a closed-loop domain's state comes from: the labelled ``observation`` (the bridge's fast
# path, with the episode's step: plans seeded as rgg eval's) or ``joint_states`` (a robot driver's
# sensor_msgs/JointState, joints matched by name).
STATE_INPUTS = ("observation", "joint_states")
# One torch thread: the node's models are small, and a second thread on a machine whose other
# core is busy (the simulator, a recorder, other jobs) spins in OpenMP barriers; measured 15x
# slower plans on the 2-core machine under load.
DEFAULT_TORCH_THREADS = 1
MAX_TORCH_THREADS = 256
MAX_MEMORY_MB = 1 << 30        # a petabyte: beyond any machine, so any real limit fits
MAX_SEED = 2**63 - 1           # torch.Generator.manual_seed takes a 64-bit seed
DEFAULTS = PlannerConfig()     # every planner default lives there

Check = Callable[[Any], str | None]   # the reason a value is refused, or None


def _one_of(choices) -> Check:
    return lambda v: None if v in choices else f"must be one of {', '.join(choices)}, got {v!r}"


def _non_empty(v) -> str | None:
    return None if isinstance(v, str) and v.strip() else "must be a non-empty string"


def _non_negative(v) -> str | None:
    return None if math.isfinite(v) and v >= 0 else f"must be a finite number >= 0, got {v!r}"


def _positive(v) -> str | None:
    return None if math.isfinite(v) and v > 0 else f"must be a finite number > 0, got {v!r}"


def _trusted_list(v) -> str | None:
    from rgg_ros.trusted_bundles import parse_trusted

    try:
        parse_trusted(v)
    except ValueError as e:
        return str(e).removeprefix("trusted_bundles ")
    return None


def _int_range(lo: int, hi: int) -> Check:
    return lambda v: None if lo <= v <= hi else f"must be in [{lo}, {hi}], got {v!r}"


@dataclass(frozen=True)
class PlannerParameter:
    name: str
    default: Any                 # its type is the parameter's type
    description: str
    configure_time: bool         # read at configure; refused while configured
    check: Check | None = None
    read_only: bool = False      # read once at start-up

    @property
    def type_name(self) -> str:
        return TYPE_NAMES[type(self.default)]


# ROS parameter type names (as `ros2 param describe` prints them), by the default's python type.
TYPE_NAMES = {bool: "bool", int: "integer", float: "double", str: "string"}


def type_refusal(spec: PlannerParameter, value) -> str | None:
    """Why ``value`` has the wrong type for ``spec`` (None if it fits). bool is an int subclass in
    python, so it is told apart first; an integer fits a double."""
    expected = type(spec.default)
    if isinstance(value, bool) or expected is bool:
        fits = isinstance(value, bool) and expected is bool
    elif expected is float:
        fits = isinstance(value, (int, float))
    else:
        fits = isinstance(value, expected)
    if fits:
        return None
    got = "not set" if value is None else TYPE_NAMES.get(type(value), type(value).__name__)
    return f"must be of type {spec.type_name}, got {got} {clip(repr(value))}"


def coerce(name: str, value):
    """The value as the parameter's type: an integer given for a double becomes that double."""
    spec = BY_NAME.get(name)
    if spec is not None and type(spec.default) is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


PARAMETERS: tuple[PlannerParameter, ...] = (
    PlannerParameter("bundle", DEFAULT_BUNDLE, "shipped bundle name (maze2d-large, ...) or bundle folder path",
                     True, _non_empty),
    PlannerParameter("env", "", "the task to plan for ('': the bundle's own); a model plans another task of its "
                     "dataset (kuka-stacking-conditional with the kuka-stacking bundle)", True),
    PlannerParameter("preset", "", f"named planner settings over the bundle's defaults: "
                     f"{'; '.join(f'{q.name}: {q.purpose}' for q in PRESETS.values())} ('': none; parameters given "
                     f"beside it win)", True, _one_of(("", *PRESETS))),
    PlannerParameter("method", DEFAULTS.method, f"planning method: {', '.join(SERVED)} (the bundle must support "
                     f"it)", True, _one_of(SERVED)),
    PlannerParameter("sampler", DEFAULTS.sampler.sampler, f"denoising sampler: {', '.join(SAMPLERS)}", True,
                     _one_of(SAMPLERS)),
    PlannerParameter("n_steps", DEFAULTS.sampler.n_steps, "ddim steps (0: every diffusion step; ddpm needs 0)", True,
                     _int_range(0, 1 << 20)),
    PlannerParameter("alpha", DEFAULTS.guidance.alpha, "RGG: overall guidance scale (paper alpha)", True,
                     _non_negative),
    PlannerParameter("n_guide_steps", DEFAULTS.guidance.n_guide_steps, "gradient steps before each denoising "
                     "step (Diffuser's: 2)", True, _int_range(1, 100)),
    PlannerParameter("beta", DEFAULTS.guidance.beta, "RGG: restoration gap guidance weight (paper beta)", True,
                     _non_negative),
    PlannerParameter("lambda", DEFAULTS.guidance.lambda_, "RGG+: attribution map regularization weight (paper "
                     "lambda)", True, _non_negative),
    PlannerParameter("attribution", DEFAULTS.guidance.attribution, f"RGG+: attribution method: "
                     f"{', '.join(ATTRIBUTIONS)}", True, _one_of(ATTRIBUTIONS)),
    PlannerParameter("tv_mode", DEFAULTS.guidance.tv_mode, f"RGG+: how the attribution TV is differentiated: "
                     f"{', '.join(TV_MODES)} (finite_ and forward_difference: exact's gradient for saliency, "
                     f"faster)", True, _one_of(TV_MODES)),
    PlannerParameter("pick", DEFAULTS.guidance.pick, f"RGG / RGG+: which candidate is kept: {', '.join(PICKS)} "
                     f"(objective: the lowest -J + beta G + lambda TV, the official code's)", True, _one_of(PICKS)),
    PlannerParameter("restorations", DEFAULTS.selection.restorations, f"gap-rank: restorations per candidate its "
                     f"gap is measured with (0: the domain's, Maze2D 10; at most {MAX_RESTORATIONS})", True,
                     _int_range(0, MAX_RESTORATIONS)),
    PlannerParameter("restoration_steps", DEFAULTS.selection.restoration_steps, "gap-rank: DDIM steps of each "
                     "restoration (0: the domain's, Maze2D 8)", True, _int_range(0, 1 << 10)),
    PlannerParameter("state_input", STATE_INPUTS[0], f"where a closed-loop task reads its state: "
                     f"{' or '.join(STATE_INPUTS)} (sensor_msgs/JointState, joints matched by name; stacking: "
                     f"with block_poses paired by stamp and stacking_goal)", True,
                     _one_of(STATE_INPUTS)),
    PlannerParameter("inference", DEFAULT_INFERENCE, f"how the networks run: {', '.join(INFERENCE_MODES)} "
                     f"(fast: traced, small-batch convolution kernels; eager: plain modules; auto: fast where "
                     f"the bundle's domain replans every control step)", True, _one_of(INFERENCE_MODES)),
    PlannerParameter("device", DEFAULT_DEVICE, f"torch device of the planner's networks: {', '.join(DEVICE_NAMES)} "
                     f"(auto: cuda when torch sees one, else mps, else cpu); one this machine lacks is refused at "
                     f"configure", True, device_problem),
    PlannerParameter("max_memory_mb", 0, "the most memory the planner may need by its estimate (weights, and the "
                     "activations of candidates x knots x channels per U-Net level, kept for the backward pass "
                     "where guidance takes gradients), in MB; a configuration estimated above it is refused at "
                     "configure, a plan drawing more candidates than fit is refused (INVALID_INPUT); 0: half of "
                     "the memory available when the node configures", True, _int_range(0, MAX_MEMORY_MB)),
    PlannerParameter("n_samples", DEFAULTS.selection.n_samples, f"samples per plan (0: the method's default; "
                     f"at most {MAX_SAMPLES})", False, _int_range(0, MAX_SAMPLES)),
    PlannerParameter("seed", 0, "sampling seed, the same for every plan (same request, same plan)", False,
                     _int_range(0, MAX_SEED)),
    PlannerParameter("frame_id", DEFAULT_FRAME, "frame of plans (global_frame, where given, overrides it); starts "
                     "and goals in another frame are transformed into it through TF", False, _non_empty),
    PlannerParameter("global_frame", "", "as Nav2's: the frame plans are made in ('': frame_id)", False),
    PlannerParameter("robot_base_frame", DEFAULT_BASE_FRAME, "as Nav2's: the robot's frame on TF; the "
                     "global_frame -> robot_base_frame transform is the start when no odometry has come "
                     "(always with start_from_tf)", False, _non_empty),
    PlannerParameter("transform_tolerance", DEFAULT_TRANSFORM_TOLERANCE_S, "as Nav2's: seconds a TF lookup may "
                     "reach past the newest (or before the oldest) transform", False, _non_negative),
    PlannerParameter("tolerance", 0.0, "as NavFn's: meters a goal inside a wall or outside the map may move, to "
                     "the nearest free goal (beyond it: refused, naming the distance); a GetPlan call's own "
                     "tolerance, when > 0, is used instead for that call", False, _non_negative),
    PlannerParameter("start_from_tf", False, "plan every goal without a start from the robot's TF pose "
                     "(global_frame -> robot_base_frame), as Nav2 does; false: from the newest odometry, and "
                     "from TF only while no odometry has come", False),
    PlannerParameter("gap_threshold", DEFAULTS.selection.gap_threshold,
                     "b: a plan whose predicted restoration gap exceeds it is flagged (WARN); "
                     "0: the gap bundle's calibrated b", False, _non_negative),
    PlannerParameter("max_replans", DEFAULTS.selection.max_replans,
                     f"rejection: draw a plan again (new seed) up to this many times while its gap exceeds "
                     f"gap_threshold (0: off; at most {MAX_REPLANS})", False, _int_range(0, MAX_REPLANS)),
    PlannerParameter("on_rejection", DEFAULTS.selection.on_rejection,
                     "after the last replan: warn (serve the lowest-gap plan, WARN) or refuse (NO_VALID_PATH)",
                     False, _one_of(ON_REJECTION)),
    PlannerParameter("max_state_age_s", 0.0, "oldest start state (odometry / observation) a goal is planned "
                     "from, in seconds of the node's clock (0: any age)", False, _non_negative),
    PlannerParameter("on_stale_start", "refuse", f"a goal whose start state is older than max_state_age_s: "
                     f"{' (STALE_START) or '.join(ON_STALE_START)} (plan, WARN)", False, _one_of(ON_STALE_START)),
    PlannerParameter("torch_threads", DEFAULT_TORCH_THREADS, "torch threads of the planning thread (0: torch's "
                     "default, one per core; more than one only contends on a busy machine)", False,
                     _int_range(0, MAX_TORCH_THREADS), read_only=True),
    PlannerParameter("autostart", False, "configure and activate at start-up, for a node run on its own; false "
                     "(the default, as Nav2's servers): a lifecycle manager configures and activates it",
                     False, read_only=True),
    PlannerParameter("trusted_bundles", "", "content hashes (sha256, comma or space separated) of the only "
                     "bundles this node loads (its Diffuser, gap predictor, value function); empty: any intact "
                     "bundle", False, _trusted_list, read_only=True),
    PlannerParameter("lock_parameters", False, "refuse set_parameters of every configure-time parameter "
                     "(bundle, method, ...) in any lifecycle state: only start-up values are ever loaded",
                     False, read_only=True),
)
BY_NAME = {p.name: p for p in PARAMETERS}


# rclpy's own parameters that a locked node freezes too: use_sim_time switches the clock that
# stamps plans and ages start states
LOCKED_ROS_PARAMETERS = ("use_sim_time",)


def refusal(name: str, value, configured: bool, locked: bool = False) -> str | None:
    """Why setting ``name`` to ``value`` is refused now, or None if it is accepted. ``locked``
    (lock_parameters): configure-time parameters are refused from set_parameters in any state."""
    spec = BY_NAME.get(name)
    if spec is None:
        if locked and name in LOCKED_ROS_PARAMETERS:
            return f"{name} is locked (lock_parameters): it is only read from the start-up parameters"
        return None  # not ours: rclpy handles it
    if reason := type_refusal(spec, value):
        return f"{name} {reason}"
    if spec.check and (reason := spec.check(coerce(name, value))):
        return f"{name} {reason}"
    if spec.configure_time and locked:
        return f"{name} is locked (lock_parameters): it is only read from the start-up parameters"
    if spec.configure_time and configured:
        return (f"{name} is read when the node is configured; deactivate and clean up the node, "
                f"set it, then configure again")
    return None


# Parameter -> PlannerConfig's flat name, for the parameters that choose the planner
PLANNER_SETTINGS = {"method": "method", "sampler": "sampler", "n_steps": "n_steps", "alpha": "alpha",
                    "n_guide_steps": "n_guide_steps", "beta": "beta",
                    "lambda": "lambda_", "attribution": "attribution", "tv_mode": "tv_mode", "pick": "pick",
                    "n_samples": "n_samples", "restorations": "restorations",
                    "restoration_steps": "restoration_steps",
                    "gap_threshold": "gap_threshold"}


def flat_values(config: PlannerConfig) -> dict:
    """``config`` by the flat names ``with_flat`` takes (the node's parameters, e.g. ``lambda_``)."""
    out = {"method": config.method}
    for part in (config.sampler, config.guidance, config.selection):
        out |= {f.name: getattr(part, f.name) for f in fields(part)}
    return out


def planner_config(values: dict, base: PlannerConfig = DEFAULTS, given: set[str] | None = None) -> PlannerConfig:
    """The PlannerConfig of the node's parameters (ValueError naming a bad combination). ``base``
    is the bundle's domain's default planner (``Domain.planner_defaults``) and ``given`` the
    parameters someone set (at start-up or since; None: all of them): a parameter never given
    takes the domain's value, so ``bundle:=hopper-medium`` alone serves the value-guided planner
    locomotion is evaluated with. Maze2D's defaults are the declared ones. A ``preset`` is laid
    over ``base`` first."""
    base = preset_config(values.get("preset", ""), base)
    chosen = {flat: values[name] for name, flat in PLANNER_SETTINGS.items() if given is None or name in given}
    return base.with_flat(**chosen)


def bundle_planner_defaults(bundle, method: str | None = None, env: str | None = None, **options) -> PlannerConfig:
    """The default planner of the domain ``bundle`` was trained for (or of ``env``, the task it
    plans), for ``method`` where one was given (a domain may guide each method its own way: RGG's
    settings per locomotion dataset); ``options``: the domain's own (locomotion: ``latency_bound``);
    BundleError if the bundle is missing."""
    from rgg_ros.bundle import diffuser_env
    from rgg_ros.domains import domain_for

    return domain_for(env or diffuser_env(bundle)).planner_defaults(method, **options)


def runtime_settings(values: dict) -> RuntimeSettings:
    return RuntimeSettings(frame_id=values["global_frame"].strip() or values["frame_id"],
                           robot_base_frame=values["robot_base_frame"],
                           transform_tolerance_s=values["transform_tolerance"], tolerance=values["tolerance"],
                           start_from_tf=values["start_from_tf"], seed=values["seed"], n_samples=values["n_samples"],
                           gap_threshold=values["gap_threshold"], max_replans=values["max_replans"],
                           on_rejection=values["on_rejection"], max_state_age_s=values["max_state_age_s"],
                           on_stale_start=values["on_stale_start"])
