"""What the three demos share (``rgg demo`` for Maze2D, locomotion and stacking): running the
closed loop and saying how it went, reading the bag back, and a lockstep demo's choice of bundle,
method and sampler. Below the dispatcher (``rgg_ros.cli.demo_cmd``) and the two lockstep demos.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

DEFAULT_EPISODES = 3
DEFAULT_LOCOMOTION_EPISODES = 1


def run_demo(cfg, on_episode, summarize, report_bag) -> int:
    """Run the closed loop and say how it went: 0 where every episode finished, nothing failed and
    ``report_bag`` found the bag usable; 130 on Ctrl-C."""
    from rgg_ros.harness.closed_loop import run_closed_loop

    try:
        result = run_closed_loop(cfg, say=say, on_episode=on_episode)
    except KeyboardInterrupt:   # the nodes were stopped on the way out
        say("interrupted")
        return 130
    for failure in result.failures:
        say(f"FAILED: {failure}")
    summarize(result)
    bag_ok = report_bag(result, cfg)
    say(f"node logs: {cfg.out_dir}/planner_node.log, {cfg.out_dir}/sim_bridge_node.log")
    return 0 if result.ok and len(result.episodes) == cfg.episodes and bag_ok else 1


def say(text: str) -> None:
    print(text, flush=True)


def say_mean_score(episodes: list[dict]) -> None:
    """The episodes' normalized score as mean +- standard error, where there are several."""
    from sim_bridge.controllers.rollout import mean_se

    if len(episodes) > 1:
        m, se = mean_se([e["normalized_score"] for e in episodes])
        say(f"normalized score over {len(episodes)} episodes: {m:.1f} +- {se:.1f}")


def read_back_bag(bag_path: Path | None, read):
    """The demo's bag as ``read`` returns it, or None, said as FAILED, where no bag was written or
    it does not read back: a demo must leave a usable bag."""
    if bag_path is None or not (bag_path / "metadata.yaml").is_file():
        say("FAILED: no bag was written")
        return None
    try:
        return read(bag_path)
    except Exception as e:  # a bag we cannot read back is a failed demo, whatever the reason
        say(f"FAILED: the bag {bag_path} does not read back: {type(e).__name__}: {e}")
        return None


@dataclass(frozen=True)
class LockstepChoice:
    """What a lockstep demo (locomotion, stacking) runs: from the flags, else the domain's planner."""

    episodes: int
    bundle: str
    methods: list
    method: str
    sampler: str
    n_steps: int


def lockstep_choice(args, domain, default_episodes: int, max_steps: int, zero_steps: str) -> LockstepChoice:
    """--episodes, --max-steps (0 to ``max_steps``; 0 means ``zero_steps``), --bundle, --method,
    --sampler and --n-steps of a lockstep demo, the domain's planner defaults where one is not
    given; refused (ValueError) here, before any process starts."""
    from rgg_ros.planner_factory import available_methods
    from rgg_ros.planner_config import SamplerConfig

    episodes = default_episodes if args.episodes is None else args.episodes
    if episodes < 1:
        raise ValueError("--episodes must be at least 1")
    if not 0 <= args.max_steps <= max_steps:
        raise ValueError(f"--max-steps must be in [0, {max_steps}] (0: {zero_steps}), got {args.max_steps}")
    bundle = args.bundle or domain.shipped_model
    defaults = domain.planner_defaults()
    methods = available_methods(bundle)          # BundleError (a ValueError) if it is missing
    method = args.method or defaults.method
    if method not in methods:
        raise ValueError(f"method {method!r} is not available for bundle {bundle}; available: {', '.join(methods)}")
    sampler = args.sampler or defaults.sampler.sampler
    n_steps = defaults.sampler.n_steps if args.n_steps is None else args.n_steps
    SamplerConfig(sampler, n_steps)              # refused here if the pair is invalid
    return LockstepChoice(episodes, bundle, methods, method, sampler, n_steps)


def report_lockstep_bag(result, read, draw) -> bool:
    """Read the bag back with ``read`` (it must be usable), say what it holds and draw the episode
    from it: ``draw(bag)`` gives (picture path, what the plans are coloured by)."""
    bag = read_back_bag(result.bag_path, read)
    if bag is None:
        return False
    say(f"bag {result.bag_path}: " + ", ".join(f"{t} {n}" for t, n in sorted(bag.counts.items())))
    try:
        picture, colour_by = draw(bag)
    except ValueError as e:
        say(f"FAILED: no picture: {e}")
        return False
    say(f"picture {picture} (plans coloured by {colour_by})")
    return True
