"""``rgg <subcommand>``: data, reference, train, label, eval, gaps, demo, bench, bag-report,
reproduce. Each subcommand lives in its own module and imports its heavy dependencies (torch,
MuJoCo) only when it runs. ``rgg research <study>`` holds the studies apart from the product; its package is imported
only when that group runs."""
from __future__ import annotations

import argparse
import importlib
import sys

# subcommand -> module exposing add_arguments(parser) and run(args) -> int
SUBCOMMANDS = {
    "data": "rgg_ros.cli.data_cmd",
    "reference": "rgg_ros.cli.reference_cmd",
    "train": "rgg_ros.cli.train_cmd",
    "label": "rgg_ros.cli.label_cmd",
    "eval": "rgg_ros.cli.eval_cmd",
    "gaps": "rgg_ros.cli.gaps_cmd",
    "bench": "rgg_ros.cli.bench_cmd",
    "demo": "rgg_ros.cli.demo_cmd",
    "bag-report": "rgg_ros.cli.bag_report_cmd",
    "reproduce": "rgg_ros.cli.reproduce_cmd",
}

# command groups parsed by their own package (imported only when the group runs): name -> (module, help)
GROUPS = {
    "research": ("rgg_ros.research.cli",
                 "studies apart from the product: selection, attribution, sweep, gap options, ..."),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rgg", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, module_name in SUBCOMMANDS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.HELP, description=module.__doc__)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    for name, (_, help_text) in GROUPS.items():  # listed in `rgg --help`; main() hands them their argv
        sub.add_parser(name, help=help_text, add_help=False)
    return parser


def run_guarded(command: str, run, args) -> int:
    """Run a parsed subcommand; bad input gives one clear line and exit code 2, no traceback."""
    try:
        return int(run(args) or 0)
    except (ValueError, FileNotFoundError) as e:
        print(f"rgg {command}: error: {e}", file=sys.stderr)
        return 2


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in GROUPS:
        return importlib.import_module(GROUPS[argv[0]][0]).main(argv[1:])
    args = build_parser().parse_args(argv)
    return run_guarded(args.command, args._run, args)


if __name__ == "__main__":
    sys.exit(main())
