"""``rgg research <study>``: the studies of the planner, apart from the product commands.

Each study lives in its own module (add_arguments(parser), run(args) -> int) and imports its heavy
dependencies only when it runs; ``rgg`` imports this module only for ``rgg research ...``.
"""
from __future__ import annotations

import argparse
import importlib

# study -> module
STUDIES = {
    "selection": "rgg_ros.research.selection_cmd",
    "attribution": "rgg_ros.research.attribution_cmd",
    "sweep": "rgg_ros.research.sweep_cmd",
    "gap-options": "rgg_ros.research.gap_options_cmd",
    "gap-threshold": "rgg_ros.research.gap_threshold_cmd",
    "gap-readings": "rgg_ros.research.gap_readings_cmd",
    "train-gap-predictor": "rgg_ros.research.gap_predictor_cmd",
    "train-discriminator": "rgg_ros.research.discriminator_cmd",
    "guide-gradient": "rgg_ros.research.guide_gradient_cmd",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rgg research", description=__doc__)
    sub = parser.add_subparsers(dest="study", required=True)
    for name, module_name in STUDIES.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.HELP, description=module.__doc__,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str]) -> int:
    from rgg_ros.cli.main import run_guarded

    args = build_parser().parse_args(argv)
    return run_guarded(f"research {args.study}", args._run, args)
