"""Run stages in order, each skipped, resumed or started afresh by its record (``records.decide``).

A stage's inputs are earlier stages: their output hashes enter its key, so a stage that reruns
and writes a different output reruns every stage after it that reads it.
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from rgg_ros.reproduce.records import (DONE, FRESH, RESUME, RUNNING, SKIP, StageRecord, Stopwatch, decide,
                                       read_record, stage_key, write_record)


@dataclass(frozen=True)
class Stage:
    name: str
    inputs: tuple[str, ...]                  # earlier stages whose output hashes this stage reads
    settings: dict                           # what it computes with (its key covers them)
    outputs: tuple[Path, ...]                # what it writes: removed before a fresh run
    run: Callable[[bool], str]               # run(resume) -> the equivalent `rgg ...` command line
    output_sha256: Callable[[], str | None]  # its output's content hash now; None while absent


@dataclass(frozen=True)
class StageOutcome:
    name: str
    action: str             # SKIP, RESUME or FRESH
    key: str
    output_sha256: str


def clear_outputs(stage: Stage) -> None:
    for path in stage.outputs:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()


def run_stages(stages: list[Stage], records_dir: Path, log: Callable[[str], None] = print) -> list[StageOutcome]:
    hashes: dict[str, str] = {}
    outcomes = []
    for stage in stages:
        missing = [n for n in stage.inputs if n not in hashes]
        if missing:
            raise ValueError(f"stage {stage.name} reads {', '.join(missing)}, which no earlier stage makes")
        inputs = {n: hashes[n] for n in stage.inputs}
        key = stage_key(stage.name, stage.settings, inputs)
        record = read_record(records_dir, stage.name)
        action = decide(record, key, stage.output_sha256())
        if action == SKIP:
            log(f"[{stage.name}] up to date ({record.output_sha256[:12]})")
        else:
            if action == FRESH:
                clear_outputs(stage)
            log(f"[{stage.name}] {'resuming' if action == RESUME else 'running'}")
            write_record(records_dir, StageRecord(stage.name, key, RUNNING, stage.settings, inputs))
            watch = Stopwatch()
            try:
                command = stage.run(action == RESUME)
            except (ValueError, FileNotFoundError) as e:   # the message names the stage it stopped in
                raise type(e)(f"stage {stage.name}: {e}") from e
            out = stage.output_sha256()
            if out is None:
                raise ValueError(f"stage {stage.name} finished without its output ({', '.join(map(str, stage.outputs))})")
            record = StageRecord(stage.name, key, DONE, stage.settings, inputs, out, command, watch.seconds)
            write_record(records_dir, record)
            log(f"[{stage.name}] done in {watch.seconds:.0f} s ({out[:12]})")
        hashes[stage.name] = record.output_sha256
        outcomes.append(StageOutcome(stage.name, action, key, record.output_sha256))
    return outcomes
