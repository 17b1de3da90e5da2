"""The stages of ``rgg reproduce`` for a locomotion dataset, each one of the product's commands
called in this process (parsed by ``rgg``'s own parser, so its flags are checked as on the command
line): data -> diffuser -> value -> labels -> gap -> eval-diffuser / eval-rgg / eval-rgg+ -> table.

Everything goes under one folder (``Layout``); the bundles sit side by side as the planner expects
them (``<env>``, ``<env>-value``, ``<env>-gap``). How fast a stage runs (``Execution``: threads,
Ray workers, training processes, device) is not in its key: it changes no setting of the result.
"""
from __future__ import annotations

import shlex
from dataclasses import asdict, dataclass
from pathlib import Path

from rgg_ros.reproduce.budgets import Budget
from rgg_ros.reproduce.pipeline import Stage
from rgg_ros.reproduce.records import read_record

METHODS = ("diffuser", "rgg", "rgg+")
CHECKPOINT = "checkpoint.safetensors"   # what a training run folder holds once it can --resume


@dataclass(frozen=True)
class Execution:
    threads: int = 1
    workers: int = 0
    ray_address: str | None = None
    nproc: int = 1
    device: str = "cpu"
    progress: bool = False


@dataclass(frozen=True)
class Layout:
    root: Path
    env: str

    @property
    def records(self) -> Path:
        return self.root / "stages"

    @property
    def data_dir(self) -> Path:
        return self.root / "data"

    def run_dir(self, what: str) -> Path:
        return self.root / "runs" / what

    @property
    def bundle(self) -> Path:
        return self.root / "bundles" / self.env

    def beside(self, suffix: str) -> Path:
        return self.root / "bundles" / f"{self.env}-{suffix}"

    @property
    def labels(self) -> Path:
        return self.root / "labels"

    def eval_result(self, method: str) -> Path:
        return self.root / "eval" / f"{method}.json"

    @property
    def table_md(self) -> Path:
        return self.root / "table.md"

    @property
    def table_json(self) -> Path:
        return self.root / "table.json"


def run_rgg(argv: list[str]) -> str:
    """Run ``rgg <argv>`` in this process; the command line it stands for. ValueError naming the
    command when it exits non-zero."""
    from rgg_ros.cli.main import build_parser

    args = build_parser().parse_args(argv)
    rc = int(args._run(args) or 0)
    command = "rgg " + shlex.join(argv)
    if rc != 0:
        raise ValueError(f"`{command}` exited with status {rc}")
    return command


def file_sha256_or_none(path: Path) -> str | None:
    from rgg_ros.bundle import file_sha256

    return file_sha256(path) if path.is_file() else None


def bundle_sha256_or_none(path: Path) -> str | None:
    from rgg_ros.bundle import CONFIG_NAME, bundle_hash

    return bundle_hash(path) if (path / CONFIG_NAME).is_file() else None


def dataset_sha256_or_none(npz: Path | None) -> str | None:
    """The content hash its sidecar records (verified whenever a command loads the arrays)."""
    from sim_bridge.data.dataset_io import read_sidecar

    if npz is None or not npz.is_file() or not npz.with_suffix(".json").is_file():
        return None
    return read_sidecar(npz.with_suffix(".json"))["content_sha256"]


def labels_sha256_or_none(folder: Path, expected_chunks: int) -> str | None:
    """sha256 over the chunk files' hashes once every chunk is written; None before."""
    import hashlib

    from rgg_ros.bundle import file_sha256

    chunks = sorted(folder.glob("chunk_*.npz"))
    if len(chunks) < expected_chunks:
        return None
    h = hashlib.sha256()
    for path in chunks:
        h.update(f"{path.name}:{file_sha256(path)}\n".encode())
    return h.hexdigest()


def resumable(run_dir: Path) -> list[str]:
    return ["--resume"] if (run_dir / CHECKPOINT).is_file() else []


class DatasetStage:
    """Where the data comes from: ``rgg data <env>`` into the layout, an npz of ours read where it
    is, or a foreign dataset (``minari:`` / ``d4rl:``) converted into the layout."""

    def __init__(self, layout: Layout, budget: Budget, dataset: str | None, execution: Execution):
        from rgg_ros.datasets.source import NPZ, parse_source

        self.layout, self.budget, self.execution = layout, budget, execution
        self.source = None if dataset is None else parse_source(dataset)
        self.external = self.source is not None and self.source.kind == NPZ

    def npz(self) -> Path | None:
        if self.source is None:
            return self.layout.data_dir / f"{self.layout.env}.npz"
        if self.external:
            return Path(self.source.location)
        found = sorted(self.layout.data_dir.rglob("*.npz"))
        return found[0] if found else None

    def settings(self) -> dict:
        if self.source is None:
            return {"env": self.layout.env, "made_by": "rgg data", **asdict(self.budget.data)}
        return {"env": self.layout.env, "source": str(self.source), "fingerprint": self._fingerprint()}

    def _fingerprint(self) -> dict | None:
        """What identifies a foreign source's content (its reader's), so a changed source reruns."""
        from rgg_ros.datasets.source import D4RL, MINARI

        if self.source.kind == MINARI:
            from rgg_ros.datasets import minari_reader

            return minari_reader.read_header(self.source.location, self.layout.env)[0].fingerprint
        if self.source.kind == D4RL:
            from rgg_ros.datasets import d4rl_reader

            return d4rl_reader.read_header(self.source.location, self.layout.env).fingerprint
        return None

    def run(self, resume: bool) -> str:
        if self.source is None:
            d = self.budget.data
            return run_rgg(["data", self.layout.env, "--steps", str(d.steps), "--seed", str(d.seed),
                            "--out", str(self.layout.data_dir), *progress_flag(self.execution)])
        if self.external:
            if self.npz() is None or not self.npz().is_file():
                raise FileNotFoundError(f"{self.source}: dataset file not found")
            return f"(read {self.source} where it is)"
        from rgg_ros.datasets.resolve import resolve_foreign

        resolved = resolve_foreign(self.source, self.layout.env, root=self.layout.data_dir, log=print)
        return f"(converted {self.source} into {resolved.path})"

    def stage(self) -> Stage:
        return Stage("data", (), self.settings(), () if self.external else (self.layout.data_dir,), self.run,
                     lambda: dataset_sha256_or_none(self.npz()))


def progress_flag(execution: Execution) -> list[str]:
    return [] if execution.progress else ["--no-progress"]


def device_flags(execution: Execution) -> list[str]:
    return ["--device", execution.device]


def scale_flags(execution: Execution) -> list[str]:
    return ["--workers", str(execution.workers)] + (["--ray-address", execution.ray_address]
                                                    if execution.ray_address else [])


def eval_planner_flags(env: str, method: str, budget: Budget) -> list[str]:
    """The eval budget's planner settings as ``rgg eval`` flags (none: the domain's defaults)."""
    from rgg_ros.domains import domain_for

    e, flags = budget.eval, []
    if e.sampler is not None:
        flags += ["--sampler", e.sampler]
    if e.n_samples is not None:
        flags += ["--n-samples", str(e.n_samples)]
    if e.reference_guidance:
        g = domain_for(env).planner_defaults(method, latency_bound=False).guidance
        flags += ["--alpha", repr(g.alpha), "--n-guide-steps", str(g.n_guide_steps)]
    if e.max_steps is not None:
        flags += ["--max-steps", str(e.max_steps)]
    return flags


def locomotion_stages(env: str, budget: Budget, out: Path, dataset: str | None = None,
                      execution: Execution = Execution()) -> list[Stage]:
    from rgg_ros.reproduce.table import write_table

    layout = Layout(Path(out), env)
    data = DatasetStage(layout, budget, dataset, execution)
    x, quiet, threads = execution, progress_flag(execution), ["--threads", str(execution.threads)]

    def data_flags() -> list[str]:
        return ["--data", str(data.npz())]

    def train_diffuser(resume: bool) -> str:
        b, run_dir = budget.diffuser, layout.run_dir("diffuser")
        model = [f for name in ("horizon", "n_timesteps") if getattr(b, name) is not None
                 for f in (f"--{name.replace('_', '-')}", str(getattr(b, name)))]
        return run_rgg(["train", "diffuser", "--env", env, *data_flags(), "--steps", str(b.steps), "--dim", str(b.dim),
                        "--batch-size", str(b.batch_size), *model, "--seed", str(b.seed),
                        "--checkpoint-every", str(b.checkpoint_every), "--run-dir", str(run_dir),
                        "--bundle-out", str(layout.bundle), "--nproc", str(x.nproc), *device_flags(x), *threads,
                        *quiet, *(resumable(run_dir) if resume else [])])

    def train_value(resume: bool) -> str:
        b, run_dir = budget.value, layout.run_dir("value")
        return run_rgg(["train", "value", "--bundle", str(layout.bundle), *data_flags(), "--steps", str(b.steps),
                        "--batch-size", str(b.batch_size), "--seed", str(b.seed),
                        "--checkpoint-every", str(b.checkpoint_every), "--run-dir", str(run_dir),
                        "--bundle-out", str(layout.beside("value")), *device_flags(x), *threads, *quiet,
                        *(resumable(run_dir) if resume else [])])

    def label(resume: bool) -> str:   # a resumed labelling run skips the chunks it wrote
        b = budget.labels
        return run_rgg(["label", "--bundle", str(layout.bundle), *data_flags(), "--plans", str(b.plans),
                        "--chunk-size", str(b.chunk_size), "--batch-size", str(b.batch_size), "--seed", str(b.seed),
                        "--gap-reading", b.gap_reading, "--out", str(layout.labels), *device_flags(x),
                        *scale_flags(x), *threads, *quiet])

    def train_gap(resume: bool) -> str:
        b, run_dir = budget.gap, layout.run_dir("gap")
        return run_rgg(["train", "gap-predictor", "--bundle", str(layout.bundle), "--labels", str(layout.labels),
                        "--steps", str(b.steps), "--batch-size", str(b.batch_size), "--seed", str(b.seed),
                        "--checkpoint-every", str(b.checkpoint_every), "--run-dir", str(run_dir),
                        "--bundle-out", str(layout.beside("gap")), "--nproc", str(x.nproc), *device_flags(x),
                        *threads, *quiet, *(resumable(run_dir) if resume else [])])

    def evaluate(method: str):
        def run(resume: bool) -> str:
            e = budget.eval
            return run_rgg(["eval", "--env", env, "--bundle", str(layout.bundle), "--planner", method,
                            "--episodes", str(e.episodes), "--seed", str(e.seed), "--batch-size", str(e.batch_size),
                            *eval_planner_flags(env, method, budget), "--dataset", f"npz:{data.npz()}",
                            "--out", str(layout.eval_result(method)), *device_flags(x), *scale_flags(x), *threads,
                            *quiet])
        return run

    def table(resume: bool) -> str:
        records = {name: read_record(layout.records, name) for name in stage_names[:-1]}
        write_table(env, budget, layout, records)
        return f"(table of {', '.join(layout.eval_result(m).name for m in METHODS)})"

    labels = budget.labels
    n_chunks = -(-labels.plans // labels.chunk_size)
    stages = [
        data.stage(),
        Stage("diffuser", ("data",), {"env": env, **asdict(budget.diffuser)},
              (layout.run_dir("diffuser"), layout.bundle), train_diffuser,
              lambda: bundle_sha256_or_none(layout.bundle)),
        Stage("value", ("data", "diffuser"), asdict(budget.value), (layout.run_dir("value"), layout.beside("value")),
              train_value, lambda: bundle_sha256_or_none(layout.beside("value"))),
        Stage("labels", ("data", "diffuser", "value"), asdict(labels), (layout.labels,), label,
              lambda: labels_sha256_or_none(layout.labels, n_chunks)),
        Stage("gap", ("diffuser", "labels"), asdict(budget.gap), (layout.run_dir("gap"), layout.beside("gap")),
              train_gap, lambda: bundle_sha256_or_none(layout.beside("gap"))),
    ]
    for method in METHODS:
        needs = ("data", "diffuser", "value") + (("gap",) if method != "diffuser" else ())
        stages.append(Stage(f"eval-{method}", needs,
                            {**asdict(budget.eval), "planner_flags": eval_planner_flags(env, method, budget)},
                            (layout.eval_result(method),), evaluate(method),
                            lambda m=method: file_sha256_or_none(layout.eval_result(m))))
    stage_names = [s.name for s in stages] + ["table"]
    stages.append(Stage("table", tuple(stage_names[:-1]), {"budget": budget.to_dict(), "episode_seeds": budget.eval.seeds,
                                                        "tuning_seeds": budget.eval.tuning_seeds},
                        (layout.table_md, layout.table_json),
                        table, lambda: file_sha256_or_none(layout.table_json)))
    return stages
