"""Reproduce a paper row: ``rgg reproduce hopper-medium --budget smoke|cpu|reference``.

data -> Diffuser -> value function -> gap labels -> gap predictor -> Diffuser / RGG / RGG+
evaluated on the held-out seeds -> a table beside the paper's row (table.md, table.json under
--out). Every stage is skipped when its output is current: its record (``stages/<stage>.json``)
holds the hash of its settings and of its inputs' contents, so a changed setting or input reruns
that stage and every stage after it that reads it; an interrupted stage resumes (training from its
checkpoint, labels by chunk). The locomotion family (hopper-medium, walker2d-medium-replay, ...).
"""
from __future__ import annotations

from pathlib import Path

HELP = "the whole pipeline to a table beside the paper's row (resumable, stages skipped by hash)"
COVERED_FAMILIES = ("locomotion",)


def add_arguments(p) -> None:
    from rgg_ros.device import add_device_argument
    from rgg_ros.reproduce.budgets import PRESETS
    from rgg_ros.scale.ray_chunks import add_scale_arguments

    p.add_argument("env", help="the dataset to reproduce, e.g. hopper-medium")
    p.add_argument("--budget", default="smoke", choices=tuple(PRESETS),
                   help="smoke: minutes on a laptop CPU; cpu: the shipped bundles' settings; reference: the "
                        "paper's (a GPU) (default smoke)")
    p.add_argument("--out", help="output folder (default runs/reproduce/<env>-<budget>)")
    p.add_argument("--dataset", metavar="KIND:LOCATION",
                   help="the data instead of `rgg data <env>`: npz:PATH (read where it is), minari:ID or "
                        "d4rl:PATH.hdf5 (converted under --out)")
    p.add_argument("--threads", type=int, default=1, help="torch threads of every stage (per worker with --workers)")
    p.add_argument("--nproc", type=int, default=1, help="training processes of the Diffuser and gap predictor")
    p.add_argument("--no-progress", action="store_true")
    add_device_argument(p)
    add_scale_arguments(p)   # labels and evaluation


def check_family(env: str) -> None:
    from rgg_ros.tasks.families import family_of

    family = family_of(env)   # ValueError naming the env forms for a name no family accepts
    if family not in COVERED_FAMILIES:
        raise ValueError(f"{env} is in the {family} family; rgg reproduce covers {', '.join(COVERED_FAMILIES)} "
                         f"(hopper-medium, walker2d-medium-replay, ...)")


def run(args) -> int:
    from rgg_ros.reproduce.budgets import budget_named
    from rgg_ros.reproduce.pipeline import run_stages
    from rgg_ros.reproduce.records import SKIP
    from rgg_ros.reproduce.stages import Execution, Layout, locomotion_stages

    from rgg_ros.device import check_processes, device_from_args

    check_family(args.env)
    if args.threads < 1 or args.nproc < 1:
        raise ValueError(f"--threads and --nproc must be >= 1, got {args.threads} and {args.nproc}")
    check_processes(device_from_args(args), args.nproc)   # refused here, before the first stage writes
    budget = budget_named(args.budget)
    out = Path(args.out or f"runs/reproduce/{args.env}-{budget.name}")
    execution = Execution(threads=args.threads, workers=args.workers, ray_address=args.ray_address,
                          nproc=args.nproc, device=args.device, progress=not args.no_progress)
    stages = locomotion_stages(args.env, budget, out, args.dataset, execution)
    outcomes = run_stages(stages, Layout(out, args.env).records)
    skipped = sum(o.action == SKIP for o in outcomes)
    print(f"{len(outcomes)} stages, {skipped} up to date, {len(outcomes) - skipped} run; records in {out / 'stages'}")
    print(Layout(out, args.env).table_md.read_text(), end="")
    return 0
