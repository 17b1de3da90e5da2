"""Does the RGG+ guide steer by the true gradient of the gap predictor?

rgg research guide-gradient --bundle hopper-medium-replay-gap [--attribution all] [--plans 32]
    With lambda -> 0, eq. rgg+'s guide gradient must be -beta grad G of the plain predictor, whatever
    rule the attribution's own backward pass uses. For each attribution method and each way of
    differentiating its TV, one line: the cosine between the two and their relative error; then
    the same cosine at the bundle's configured lambda (how far the TV term turns the guide).
    Plans: N(0, I) in normalized units (where the sampler starts), at diffusion steps drawn
    uniformly from [t_stopgrad, T).
"""
from __future__ import annotations

HELP = "RGG+'s guide gradient against -beta grad G as lambda -> 0 (cosine, relative error)"
VANISHING_LAMBDA = 1e-9


def add_arguments(p) -> None:
    p.add_argument("--bundle", required=True,
                   help="a gap-predictor bundle (<diffuser>-gap) or the diffuser bundle whose -gap it reads")
    p.add_argument("--attribution", default="all", help="one attribution method, or all")
    p.add_argument("--plans", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)


def diffusion_and_gap_bundles(name: str) -> tuple[str, str]:
    """(diffuser bundle, gap bundle) from either of the two names."""
    from rgg_ros.bundle import read_config, resolve_bundle
    from rgg_ros.guidance.gap_bundle import GAP_KIND, default_gap_bundle

    path = resolve_bundle(name)
    kind = read_config(path)["kind"]
    if kind == GAP_KIND:
        if not path.name.endswith("-gap"):
            raise ValueError(f"{path}: a gap bundle whose name does not end in -gap; give its diffuser bundle instead")
        return str(path.with_name(path.name[: -len("-gap")])), str(path)
    return str(path), default_gap_bundle(str(path))


def guide_gradient_agreement(guide_cls, predictor, cfg, x, t, lambda_: float) -> tuple[float, float]:
    """(cosine, relative error) of the RGG+ guide gradient at ``lambda_`` against -beta grad G."""
    import torch

    _, grad = guide_cls(predictor, cfg, lambda_=lambda_).gradients(x, {}, t)
    xg = x.clone().requires_grad_(True)
    (true,) = torch.autograd.grad(predictor(xg, t).sum(), xg)
    reference = -cfg.beta * true
    cosine = torch.nn.functional.cosine_similarity(grad.flatten(), reference.flatten(), dim=0).item()
    return cosine, ((grad - reference).norm() / reference.norm()).item()


def run(args) -> int:
    from dataclasses import replace

    import torch

    from rgg_ros.guidance.rgg_guidance import RGGGuide
    from rgg_ros.planner_factory import make_planner
    from rgg_ros.planner_config import ATTRIBUTIONS, FINITE_DIFFERENCE_TV, TV_MODES

    torch.set_num_threads(args.threads)
    methods = ATTRIBUTIONS if args.attribution == "all" else (args.attribution,)
    unknown = set(methods) - set(ATTRIBUTIONS)
    if unknown:
        raise ValueError(f"unknown attribution {sorted(unknown)}; expected one of {', '.join(ATTRIBUTIONS)} or all")
    diffuser, gap = diffusion_and_gap_bundles(args.bundle)
    planner = make_planner(diffuser, gap_bundle=gap)
    configured = planner.domain.planner_defaults("rgg+").guidance
    predictor = planner.gap_predictor
    gen = torch.Generator().manual_seed(args.seed)
    x = torch.randn(args.plans, planner.config.knots, planner.config.transition_dim, generator=gen)
    t = torch.randint(configured.t_stopgrad, planner.config.diffusion.n_timesteps, (args.plans,), generator=gen)
    print(f"{gap} (beta {configured.beta:g}, configured lambda {configured.lambda_:g}; {args.plans} plans, "
          f"seed {args.seed}): RGG+ guide gradient against -beta grad G")
    worst = 1.0
    for method in methods:
        for mode in TV_MODES:
            if mode in FINITE_DIFFERENCE_TV and method != "saliency":
                continue
            cfg = replace(configured, attribution=method, tv_mode=mode)
            cosine, rel = guide_gradient_agreement(RGGGuide, predictor, cfg, x, t, VANISHING_LAMBDA)
            at_lambda, _ = guide_gradient_agreement(RGGGuide, predictor, cfg, x, t, configured.lambda_)
            worst = min(worst, cosine)
            print(f"  {method:15s} {mode:18s} lambda -> 0: cosine {cosine:.6f}, relative error {rel:.2e};"
                  f"  at lambda {configured.lambda_:g}: cosine {at_lambda:.4f}")
    print(f"lowest cosine as lambda -> 0: {worst:.6f}")
    return 0
