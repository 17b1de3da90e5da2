"""Print and draw the restoration-gap diagnostics recorded in a bag (as `rgg demo` writes).

One row per plan the planner made or refused: method, predicted gap, artifact flag against the
threshold b, latency (all from the planner's /diagnostics), then the episodes' scores. The
figure (beside the bag unless --out) shows the predicted gap per plan against b and the latency.
"""
from __future__ import annotations

from pathlib import Path

HELP = "report the restoration-gap diagnostics recorded in a bag (text + PNG)"


def add_arguments(p) -> None:
    p.add_argument("bag", help="bag folder (with metadata.yaml)")
    p.add_argument("--out", help="PNG path (default: <bag>-report.png beside the bag)")


def run(args) -> int:
    from rgg_ros.bags.figures import draw_plan_diagnostics
    from rgg_ros.bags.reader import read_bag
    from rgg_ros.bags.report import format_report, plan_rows

    bag = Path(args.bag)
    if not (bag / "metadata.yaml").is_file():
        raise FileNotFoundError(f"{bag}: not a rosbag2 bag (no metadata.yaml)")
    contents = read_bag(bag)
    rows = plan_rows(contents)
    print(format_report(contents, rows))
    png = Path(args.out) if args.out else bag.with_name(bag.name + "-report.png")
    draw_plan_diagnostics(rows, png, title=f"{bag}: {len(rows)} plan requests")
    print(f"picture {png}")
    return 0
