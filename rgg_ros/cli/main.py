"""``rgg <subcommand>``: data, reference, demo, ... Each subcommand lives in its own module and
imports its heavy dependencies (torch, MuJoCo) only when it runs."""
from __future__ import annotations

import argparse
import importlib
import sys

# subcommand -> module exposing add_arguments(parser) and run(args) -> int
SUBCOMMANDS = {
    "data": "rgg_ros.cli.data_cmd",
    "reference": "rgg_ros.cli.reference_cmd",
    "train": "rgg_ros.cli.train_cmd",
    "eval": "rgg_ros.cli.eval_cmd",
    "label": "rgg_ros.cli.label_cmd",
    "sweep": "rgg_ros.cli.sweep_cmd",
    "gaps": "rgg_ros.cli.gaps_cmd",
    "attribution": "rgg_ros.cli.attribution_cmd",
    "selection": "rgg_ros.cli.selection_cmd",
    "bench": "rgg_ros.cli.bench_cmd",
    "demo": "rgg_ros.cli.demo_cmd",
    "bag-report": "rgg_ros.cli.bag_report_cmd",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rgg", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, module_name in SUBCOMMANDS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.HELP, description=module.__doc__)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except (ValueError, FileNotFoundError) as e:  # bad input: one clear line, no traceback
        print(f"rgg {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
