"""The one factory that builds a planner: ``make_planner(bundle, config)``.

It sits above both the planner and the methods: the registry (``rgg_ros.methods.registry``) says
what each method needs; ``make_planner`` loads the diffusion bundle, its domain and what the method
needs (gap predictor, value function, dataset), lets the method's own module build its guide and
selection rule, and hands them to ``rgg_ros.planner.Planner``. Pure python/torch: no ROS here.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rgg_ros.bundle import (CONFIG_NAME, SHIPPED_DIR, BundleError, bundle_hash, check_bundle_location, diffuser_env,
                            load_weights_into, read_config, read_diffuser_config, resolve_bundle)
from rgg_ros.memory_estimate import resolve_limit_mb
from rgg_ros.domains import domain_for
from rgg_ros.methods.registry import DATASET, GAP_PREDICTOR, VALUE_FUNCTION, method_names, method_spec
from rgg_ros.methods.selection import MethodContext
from rgg_ros.planner import Planner
from rgg_ros.planner_memory import MemoryBudget, planner_workload
from rgg_ros.planner_config import DEFAULT_INFERENCE, PlannerConfig, SamplerConfig

AUTO_GAP_BUNDLE = "auto"  # the gap predictor beside the bundle (``<bundle>-gap``), if any
AUTO_VALUE_BUNDLE = "auto"  # the value function beside the bundle (``<bundle>-value``), if any
EXACT_GOAL_VALUE = "exact"  # a domain's own goal objective (conditional stacking: ``stacking_goal``)

__all__ = ["AUTO_GAP_BUNDLE", "AUTO_VALUE_BUNDLE", "EXACT_GOAL_VALUE", "LoadedDiffusion", "available_methods",
           "gap_bundle_for", "load_diffusion_bundle", "load_planner", "make_planner", "memory_budget", "planner_from",
           "refused_beside", "task_domain", "value_bundle_for"]


def gap_bundle_for(bundle) -> str | None:
    """The gap predictor shipped beside ``bundle`` (``<bundle>-gap``), if there is one."""
    from rgg_ros.guidance.gap_bundle import default_gap_bundle

    name = default_gap_bundle(str(Path(bundle)))  # Path: no trailing slash on a folder path
    try:
        resolve_bundle(name)
    except BundleError:
        return None
    return name


def value_bundle_for(bundle) -> str | None:
    """The value function shipped beside ``bundle`` (``<bundle>-value``), if there is one."""
    from rgg_ros.guidance.value_bundle import default_value_bundle

    name = default_value_bundle(str(Path(bundle)))
    try:
        resolve_bundle(name)
    except BundleError:
        return None
    return name


def refused_beside(bundle) -> list[str]:
    """Why each network shipped beside ``bundle`` (``-gap``, ``-value``) that exists but may not be
    loaded (outside ``$RGG_BUNDLE_ROOTS``) is left out: the methods needing it are then unavailable,
    which a deployment should hear rather than find out."""
    from rgg_ros.guidance.gap_bundle import default_gap_bundle
    from rgg_ros.guidance.value_bundle import default_value_bundle

    reasons = []
    for name in (default_gap_bundle(str(Path(bundle))), default_value_bundle(str(Path(bundle)))):
        for candidate in (Path(name), SHIPPED_DIR / name):
            if (candidate / CONFIG_NAME).is_file():
                try:
                    check_bundle_location(candidate)
                except BundleError as e:
                    reasons.append(f"{e}; the methods that need it are unavailable")
                break
    return reasons


def available_methods(bundle, served_only: bool = True) -> list[str]:
    """Methods this bundle can plan with (those the node serves, by default), in registry order.
    Raises BundleError for a missing bundle."""
    path = resolve_bundle(bundle)
    # the bundles a method may need beside this one (datasets and research nets are not checked here)
    beside = {GAP_PREDICTOR: gap_bundle_for(bundle), VALUE_FUNCTION: value_bundle_for(bundle)}
    missing = {need for need, found in beside.items() if found is None}
    domain = domain_for(diffuser_env(path))
    value_domain = domain.value_guided
    if domain.has_task_value:
        missing.discard(VALUE_FUNCTION)   # the domain computes its own J
    specs = [method_spec(name) for name in method_names()]
    return [spec.name for spec in specs
            if (spec.served or not served_only) and not spec.needs_on(value_domain) & missing]


@dataclass(frozen=True)
class LoadedDiffusion:
    """A diffuser bundle in memory: what a gap predictor or discriminator is loaded against."""

    config: object          # DiffuserConfig
    diffusion: object       # GaussianDiffusion with the bundle's weights, frozen
    bundle_id: str


def load_diffusion_bundle(name_or_path, device=None) -> LoadedDiffusion:
    """A diffuser bundle's config, model and hash; the model on ``device`` (default CPU)."""
    from rgg_ros.device import resolve_device
    from rgg_ros.diffuser_model import build_diffusion
    from rgg_ros.model_config import DiffuserConfig

    path, raw = read_diffuser_config(name_or_path)
    try:
        config = DiffuserConfig.from_dict(raw["model"])
    except (TypeError, ValueError) as e:
        raise BundleError(f"{path}: invalid model config ({e})") from None
    diffusion = build_diffusion(config)
    load_weights_into(path, diffusion, raw)
    diffusion.to(resolve_device(device))
    return LoadedDiffusion(config, diffusion.eval().requires_grad_(False), bundle_hash(path))


def make_planner(bundle, config: PlannerConfig | None = None, gap_bundle=AUTO_GAP_BUNDLE, data=None,
                 value_bundle=AUTO_VALUE_BUNDLE, env: str | None = None, goal_value: str = EXACT_GOAL_VALUE,
                 inference: str = DEFAULT_INFERENCE, device=None, max_memory_mb: float | None = None):
    """A planner for ``bundle`` configured by ``config`` (default: the domain's
    ``planner_defaults()``, ``PlannerConfig()`` for Maze2D).

    ``gap_bundle``: "auto" (the ``<bundle>-gap`` beside it, when there is one), None (no gap
    predictor) or a bundle path. With a gap predictor, plans of every method carry its predicted
    gap and attribution. ``value_bundle``: the same for the value function J of a value domain
    (``<bundle>-value``), loaded when the method needs it there. ``data``: the dataset of the
    methods that need one (default: the domain's). ``env``: plan for this task with a model trained
    for another on the same dataset (``kuka-stacking-conditional`` with the ``kuka-stacking``
    model); default the bundle's own. ``goal_value``: on a domain with its own goal objective,
    "exact" (that objective) or a pair-classifier bundle whose learned J replaces it
    (``rgg_ros.domains.stacking_pairs``). ``inference``: how the networks run, "auto" (the
    domain's choice), "fast" or "eager" (``rgg_ros.diffusion.inference_mode``). ``device``: where
    the planner's networks run (``rgg_ros.device``; default CPU; everything is loaded on the CPU and
    moved there by the Planner). ``max_memory_mb``: the most memory the planner may need by its
    estimate (``rgg_ros.memory_estimate``), checked before any network is built and again for each
    plan's batch; None or 0: half of the memory this machine has available. Raises ValueError
    naming what is missing, the steps the bundle does not have, or the estimate over the limit
    (``MemoryLimitError``).
    """
    from rgg_ros.diffusion.normalizers import normalizer_from_dict
    from rgg_ros.guidance.gap_bundle import load_gap_predictor
    from rgg_ros.guidance.value_bundle import load_value_function
    if config is None:
        config = domain_for(diffuser_env(bundle)).planner_defaults()
    spec = method_spec(config.method)
    gap = gap_bundle_for(bundle) if gap_bundle == AUTO_GAP_BUNDLE else gap_bundle
    if GAP_PREDICTOR in spec.needs and gap is None:
        raise ValueError(f"method {spec.name!r} needs a gap predictor bundle; none beside {bundle!s} "
                         f"(available: {', '.join(available_methods(bundle, served_only=False))})")
    budget = memory_budget(bundle, config, env, gap, value_bundle, goal_value, max_memory_mb)
    budget.check()    # before a network is built: a configuration that cannot fit is refused by name
    base = load_diffusion_bundle(bundle)
    model_config, diffusion, bundle_id = base.config, base.diffusion, base.bundle_id
    n_timesteps = model_config.diffusion.n_timesteps
    if config.sampler.steps is not None and not 1 <= config.sampler.steps <= n_timesteps:
        raise ValueError(f"n_steps={config.sampler.steps}: bundle {bundle!s} has {n_timesteps} diffusion steps")
    domain = task_domain(model_config.env, env)
    predictor = gap_id = None
    if gap is not None:
        predictor, gap_id = load_gap_predictor(gap, base)
    value = value_id = None
    task_value = domain.task_value_function(normalizer_from_dict(model_config.normalizer))
    task_value_id = f"{model_config.env}:task-objective"
    if goal_value != EXACT_GOAL_VALUE:
        if task_value is None:
            raise ValueError(f"goal_value {goal_value!r}: {domain.env} has no goal objective to replace")
        from rgg_ros.domains.stacking_pairs import load_pair_goal_value

        task_value, task_value_id = load_pair_goal_value(goal_value, base, normalizer_from_dict(model_config.normalizer),
                                                         domain.task)
    if task_value is not None and VALUE_FUNCTION in spec.needs_on(domain.value_guided):
        value, value_id = task_value, task_value_id
    elif VALUE_FUNCTION in spec.needs_on(domain.value_guided):
        named = value_bundle_for(bundle) if value_bundle == AUTO_VALUE_BUNDLE else value_bundle
        if named is None:
            raise ValueError(f"method {spec.name!r} on {model_config.env} is value-guided and needs a value function "
                             f"bundle; none beside {bundle!s} (train one: rgg train value --bundle {bundle!s})")
        value, value_id = load_value_function(named, base)
    ctx = MethodContext(diffusion=diffusion, normalizer=normalizer_from_dict(model_config.normalizer),
                        model_config=model_config, domain=domain, guidance=config.guidance, bundle=str(bundle),
                        gap_predictor=predictor, value_function=value, base=base, selection=config.selection,
                        load_dataset=(lambda: domain.load_dataset(data or domain.default_dataset()))
                        if DATASET in spec.needs else None)
    selection = spec.build(ctx)
    planner = Planner(model_config, diffusion, ctx.normalizer, domain, config, selection, bundle_id, predictor, gap_id,
                      value, value_id, inference=inference, device=device)
    planner.memory_budget = budget
    return planner


def memory_budget(bundle, config: PlannerConfig, env: str | None = None, gap_bundle=None,
                  value_bundle=AUTO_VALUE_BUNDLE, goal_value: str = EXACT_GOAL_VALUE,
                  max_memory_mb: float | None = None) -> MemoryBudget:
    """What planning ``bundle`` with ``config`` will need, from the validated configs of the bundle
    and of the gap predictor (``gap_bundle``: a name or path, None for none) and value function it
    loads, before any of them is built."""
    _, raw = read_diffuser_config(bundle)
    model = raw["model"]
    domain = task_domain(model["env"], env)
    gap_model = read_config(resolve_bundle(gap_bundle))["model"] if gap_bundle is not None else None
    value_model = None
    own_value = domain.has_task_value and goal_value == EXACT_GOAL_VALUE   # computed, no network
    if VALUE_FUNCTION in method_spec(config.method).needs_on(domain.value_guided) and not own_value:
        named = value_bundle_for(bundle) if value_bundle == AUTO_VALUE_BUNDLE else value_bundle
        if named is not None:
            value_model = read_config(resolve_bundle(named))["model"]
    shape, work = planner_workload(model, config, domain, gap_model, value_model)
    return MemoryBudget(shape, work, resolve_limit_mb(max_memory_mb), f"bundle {bundle!s} ({config.method})")


def task_domain(model_env: str, env: str | None):
    """The domain of ``env`` for a model trained for ``model_env``: they must share a dataset."""
    domain = domain_for(model_env if env is None else env)
    if env is not None and env != model_env and \
            Path(domain.default_dataset()) != Path(domain_for(model_env).default_dataset()):
        raise ValueError(f"a model trained for {model_env} cannot plan {env} (another dataset)")
    return domain


def planner_from(base, config: PlannerConfig, gap_predictor=None, gap_bundle_id: str | None = None,
                 value_function=None):
    """A planner sharing ``base``'s loaded model with another config (and, optionally, a gap
    predictor or value function held in memory): for benchmarks and tests that compare methods on
    one model."""
    predictor = gap_predictor if gap_predictor is not None else base.gap_predictor
    value = value_function if value_function is not None else base.value_function
    ctx = MethodContext(diffusion=base.diffusion, normalizer=base.normalizer, model_config=base.config,
                        domain=base.domain, guidance=config.guidance, bundle=str(base.bundle_id),
                        gap_predictor=predictor, value_function=value, selection=config.selection)
    selection = method_spec(config.method).build(ctx)
    return Planner(base.config, base.diffusion, base.normalizer, base.domain, config, selection, base.bundle_id,
                   predictor, gap_bundle_id or base.gap_bundle_id, value, base.value_bundle_id,
                   inference=base.inference, device=base.device)


def load_planner(name_or_path, config: PlannerConfig | SamplerConfig | None = None, gap_bundle=None, data=None,
                 device=None) -> Planner:
    """``make_planner`` with no gap predictor unless the method needs one (or one is named): a bare
    SamplerConfig (or no config) means unguided Diffuser drawn with it; ``device``: where it plans."""
    if isinstance(config, SamplerConfig):
        config = PlannerConfig(method="diffuser", sampler=config)
    config = config or PlannerConfig(method="diffuser")
    needs_gap = gap_bundle is None and GAP_PREDICTOR in method_spec(config.method).needs
    return make_planner(name_or_path, config, AUTO_GAP_BUNDLE if needs_gap else gap_bundle, data, device=device)
