"""Evaluate a planner with its domain's protocol and write results JSON (plus a PNG for Maze2D).

Maze2D: plan once at the episode start, follow the plan with Diffuser's controller to the time
limit. --strict-walls ends an episode at its first wall contact (what a robot that must not touch
walls needs); the paper's protocol stays the default.

Locomotion (hopper-medium, ...): closed loop, receding horizon: plan at every control step from
the current state, execute the first planned action, up to 1,000 steps or a fall; 15 episodes
(seeds 0-14) by default. Reports the D4RL-normalized score +- SE, the fall rate and the dynamic
error of the plans (their first planned next state against the simulator's).

Episodes run in chunks of --batch-size (closed loop: in lockstep); --workers N / --ray-address
run the chunks as Ray tasks with the same results (docs/scale-out.md). --device plans on a GPU
(cuda, cuda:N, mps, auto; default cpu); the simulator stays on the CPU.
"""
from __future__ import annotations

import json
from pathlib import Path

HELP = "closed-loop evaluation in the simulator (results JSON + PNG)"
EXPERT = "expert"   # the data-collecting expert's own plan under the same protocol


def add_arguments(p) -> None:
    from rgg_ros.cli.dataset_source import add_dataset_arguments
    from rgg_ros.cli.planner_args import add_planner_arguments

    p.add_argument("--env", help="the env to evaluate on (default: the env of --dataset)")
    p.add_argument("--multi-task", action="store_true", help="Multi2D: a random goal per episode")
    add_planner_arguments(p, extra_methods=(EXPERT,))
    p.add_argument("--bundle", help="bundle name or path (default: the shipped bundle for --env)")
    p.add_argument("--goal-value", default="exact",
                   help="kuka-stacking-conditional: the goal objective J, 'exact' (default) or a pair-classifier "
                        "bundle (e.g. rgg_ros/models/kuka-stacking-pairs)")
    p.add_argument("--episodes", type=int, help="default 200 (locomotion: 15, seeds 0-14)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--strict-walls", action="store_true")
    p.add_argument("--max-steps", type=int, help="locomotion: end episodes after this many control steps "
                                                 "(default: the 1,000-step time limit)")
    p.add_argument("--batch-size", type=int, default=50)
    add_dataset_arguments(p, "the realism / rarity / knn rankings", sources=True)
    p.add_argument("--out", required=True, help="results JSON path (the PNG goes beside it)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (per worker with --workers)")
    p.add_argument("--no-progress", action="store_true")
    from rgg_ros.device import add_device_argument
    from rgg_ros.scale.ray_chunks import add_scale_arguments

    add_device_argument(p)

    add_scale_arguments(p)   # the chunks are the --batch-size batches of episodes


def make_planner(args):
    """The planner of --planner through the one factory nodes use too (``rgg_ros.planner_factory``).

    Diffuser gets no gap predictor unless --gap-bundle names one, so its plans are timed alone.
    """
    from rgg_ros.cli.planner_args import planner_config_from_args
    from rgg_ros.device import device_from_args
    from rgg_ros.evaluation.expert_planner import ExpertPlanner
    from rgg_ros.planner_factory import AUTO_GAP_BUNDLE, make_planner as build
    from rgg_ros.methods.registry import DATASET, method_spec

    from rgg_ros.domains import domain_for

    device = device_from_args(args)   # refused here, before anything is loaded, if it is not there
    bundle = args.bundle or domain_for(args.env).shipped_model
    expert = args.method == EXPERT
    config = planner_config_from_args(args, method="diffuser" if expert else None,
                                      base=domain_for(args.env).planner_defaults(None if expert else args.method))
    gap = args.gap_bundle or (None if config.method == "diffuser" else AUTO_GAP_BUNDLE)
    data = None
    if DATASET in method_spec(config.method).needs:
        from rgg_ros.cli.dataset_source import ensure_dataset

        data = ensure_dataset(args.env, args.data, args.data_steps, progress=not args.no_progress,
                              dataset=getattr(args, "dataset", None))
    model = build(bundle, config, gap_bundle=gap, data=data, env=args.env,
                  goal_value=getattr(args, "goal_value", "exact"), inference=args.inference, device=device,
                  max_memory_mb=args.max_memory_mb)
    if expert:
        return ExpertPlanner(args.env, model.config.horizon, model.config.stride)
    return model


KEEP_PATHS = 8   # episodes drawn in the PNG


def use_dataset(domain, args) -> None:
    """What --dataset tells the domain: its reference returns score the episodes (where it carries
    them), and a locomotion dynamic check is scaled on it rather than on the default dataset."""
    from rgg_ros.cli.dataset_source import resolve_dataset

    resolved = resolve_dataset(args.dataset, args.env, progress=not args.no_progress)
    domain.score_reference = resolved.reference
    if hasattr(domain, "scale_dynamics_on"):
        domain.scale_dynamics_on(resolved.path)


def eval_context(args):
    """(planner, EvalConfig) of the flags."""
    import torch

    from rgg_ros.cli.dataset_source import env_from_dataset
    from rgg_ros.evaluation.episodes import EvalConfig

    torch.set_num_threads(args.threads)
    env_from_dataset(args)
    planner = make_planner(args)
    if getattr(args, "dataset", None) is not None:
        use_dataset(planner.domain, args)
    episodes = args.episodes or planner.domain.default_episodes
    cfg = EvalConfig(env=args.env, episodes=episodes, seed=args.seed, multi_task=args.multi_task,
                     strict_walls=args.strict_walls, batch_size=args.batch_size, n_samples=planner.n_samples,
                     max_steps=args.max_steps)
    return planner, cfg


def worker_context(spec):
    """What a Ray worker runs batches of episodes with."""
    from rgg_ros.evaluation.episodes import EpisodeContext

    return EpisodeContext(*eval_context(spec), keep_paths=KEEP_PATHS)


def run(args) -> int:
    from rgg_ros.evaluation.episodes import evaluate
    from rgg_ros.evaluation.figures import plot_plans
    from rgg_ros.scale.ray_chunks import ChunkRunner, scale_from_args, worker_spec

    planner, cfg = eval_context(args)
    runner = ChunkRunner(scale_from_args(args), setup=worker_context, spec=worker_spec(args))

    results = evaluate(planner, cfg, progress=not args.no_progress, keep_paths=KEEP_PATHS, runner=runner)
    drawn = results.pop("_drawn")
    results["score_references"] = planner.domain.score_references()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=1))
    refs = results["score_references"]
    if planner.domain.closed_loop:
        print_closed_loop(results)
        if refs is not None:
            print(f"  normalized with {refs['source']} (random {refs['random']:g}, expert {refs['expert']:g})")
        print(f"wrote {out}")
        return 0
    for d, e in zip(drawn, results["per_episode"]):
        d["label"] = f"ep {e['episode']}: score {e['score']:.0f}" + (" ARTIFACT" if e["artifact"] else "")
    png = plot_plans(args.env, drawn, out.with_suffix(".png"),
                     title=f"{results['planner']} on {args.env}{' Multi2D' if args.multi_task else ''}")
    s = results["score"]
    print(f"{results['planner']} {args.env}{' multi2d' if args.multi_task else ''}"
          f"{' strict-walls' if args.strict_walls else ''}: score {s['mean']:.1f} +- {s['se']:.1f} "
          f"over {results['episodes']} episodes, success {100 * results['success_rate']:.0f}%, "
          f"artifacts {100 * results['artifact_rate']:.1f}% ({100 * results['artifact_rate_inflated']:.1f}% "
          f"with walls inflated by the ball radius), collisions {100 * results['collision_rate']:.1f}%, "
          f"latency p50 {results['latency_ms']['p50']:.1f} ms/plan")
    if refs is not None:
        print(f"  normalized with {refs['source']} (random {refs['random']:g}, expert {refs['expert']:g})")
    if results["own_score"]:
        print(f"  own-normalized score {results['own_score']['mean']:.1f} +- {results['own_score']['se']:.1f}")
    print(f"wrote {out} and {png}")
    return 0


def print_closed_loop(results: dict) -> None:
    if "fall_rate" not in results:
        return print_plan_sequence(results)
    s, d, inf = results["score"], results.get("dynamic_error"), results.get("infeasible_plan_rate")
    dyn = f"dynamic error {d['mean']:.3f} +- {d['se']:.3f}" if d else "dynamic error n/a"
    infeasible = f"{100 * inf['mean']:.1f}%" if inf else "n/a"
    print(f"{results['planner']} {results['env']}: score {s['mean']:.1f} +- {s['se']:.1f} over {results['episodes']} "
          f"episodes, falls {100 * results['fall_rate']:.0f}%, {dyn} (dataset std units), "
          f"infeasible plans {infeasible}, latency p50 {results['latency_ms']['p50']:.0f} ms per control step")


def print_plan_sequence(results: dict) -> None:
    """Block stacking: the score beside each artifact kind's rate."""
    from rgg_ros.domains.stacking_checks import KINDS

    s, h = results["score"], results["tower_height"]
    kinds = ", ".join(f"{k.replace('_', ' ')} {100 * results[k + '_rate']:.0f}%" for k in KINDS)
    print(f"{results['planner']} {results['env']}: score {s['mean']:.1f} +- {s['se']:.1f} over {results['episodes']} "
          f"episodes (tower height {h['mean']:.2f} +- {h['se']:.2f}), episodes with an artifact "
          f"{100 * results['artifact_rate']:.0f}% ({kinds}), latency p50 {results['latency_ms']['p50']:.0f} ms per plan batch")
