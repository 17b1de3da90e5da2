"""``rgg bench soak``: the planner_node parameters of the arguments, the run, the printed report."""
from __future__ import annotations


def soak_node_params(args) -> tuple[dict, str]:
    """(planner_node's parameters, a line naming the planner) of ``rgg bench soak``'s arguments:
    the shipped model of ``--env`` unless ``--bundle``; Maze2D DDIM-8 unless told, a closed-loop
    task the domain's sampler and method."""
    from rgg_ros.bundle import diffuser_env
    from rgg_ros.domains import domain_for
    from rgg_ros.nodes.planner_parameters import bundle_planner_defaults
    from rgg_ros.planner_config import PlannerConfig, SamplerConfig

    domain = domain_for(args.env)
    bundle = args.bundle or domain.shipped_model
    params = {"bundle": bundle}
    sampler, n_steps = args.sampler, args.n_steps
    if not domain.closed_loop or sampler is not None or n_steps is not None:
        sampler, n_steps = sampler or "ddim", 8 if n_steps is None else n_steps
        SamplerConfig(sampler, n_steps)   # refused here if the pair is invalid
        params |= {"sampler": sampler, "n_steps": n_steps}
    if args.method:
        params["method"] = args.method
    if args.device != "cpu":
        params["device"] = args.device
    if domain.closed_loop:
        if diffuser_env(bundle) != args.env:
            params["env"] = args.env     # a model of the dataset planning another task of it
        d = bundle_planner_defaults(bundle, args.method, args.env)
        method, sampler, n_steps = args.method or d.method, sampler or d.sampler.sampler, \
            d.sampler.n_steps if n_steps is None else n_steps
    else:
        method = args.method or PlannerConfig().method
    return params, f"bundle {bundle}, task {args.env}, method {method}, sampler {sampler}-{n_steps or 'all'}"


def run_soak_command(args) -> int:
    from rgg_ros.device import device_from_args
    from rgg_ros.harness.soak import SOAK_DOMAIN_ID, SoakConfig, run_soak
    from rgg_ros.harness.soak_report import RSS_GROWTH_BOUND_MB, format_soak_report

    device_from_args(args)   # refused here if it is not there (the node would refuse it at configure)
    params, planner = soak_node_params(args)
    cfg = SoakConfig(env=args.env, node_params=params, plans=args.plans, warmup=args.warmup,
                     rss_every=args.rss_every, request_kind=args.request, seed=args.seed,
                     domain_id=SOAK_DOMAIN_ID if args.domain_id is None else args.domain_id,
                     rss_growth_bound_mb=RSS_GROWTH_BOUND_MB if args.rss_bound_mb is None else args.rss_bound_mb,
                     out_dir=args.out, progress=not args.no_progress)
    print(f"soak: {cfg.plans} plans (seed {cfg.seed}) from one planner_node ({planner}), ROS domain {cfg.domain_id}, "
          f"discovery on localhost only", flush=True)
    report = run_soak(cfg, say=lambda text: print(text, flush=True))
    print(format_soak_report(report))
    return 0 if report.ok else 1
