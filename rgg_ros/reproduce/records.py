"""Stage records: what a stage was computed from, so a later run knows whether its output is current.

A stage's key is the sha256 of its settings and its inputs' content hashes. Its record
(``stages/<name>.json`` under the pipeline's folder) holds that key, its status and its output's
content hash. The next run skips the stage when the record is done, its key equals the key of
today's settings and inputs, and the output still hashes as recorded; resumes it when the record
says it was started with the same key and never finished; and starts it afresh otherwise.
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

RUNNING, DONE = "running", "done"
SKIP, RESUME, FRESH = "skip", "resume", "fresh"


def stage_key(name: str, settings: dict, inputs: dict[str, str]) -> str:
    """sha256 of the stage's name, settings and input hashes, in canonical JSON."""
    body = {"stage": name, "settings": settings, "inputs": dict(sorted(inputs.items()))}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class StageRecord:
    name: str
    key: str
    status: str
    settings: dict
    inputs: dict
    output_sha256: str | None = None
    command: str | None = None
    seconds: float | None = None

    def to_dict(self) -> dict:
        return dict(self.__dict__)

    @classmethod
    def from_dict(cls, d: dict) -> "StageRecord":
        return cls(**{k: d.get(k) for k in cls.__dataclass_fields__})


def decide(record: StageRecord | None, key: str, output_sha256: str | None) -> str:
    """SKIP, RESUME or FRESH for a stage whose key today is ``key`` and whose output hashes to
    ``output_sha256`` now (None: absent)."""
    if record is None or record.key != key:
        return FRESH
    if record.status == DONE:
        return SKIP if output_sha256 is not None and output_sha256 == record.output_sha256 else FRESH
    return RESUME


def record_path(records_dir: Path, name: str) -> Path:
    return Path(records_dir) / f"{name}.json"


def read_record(records_dir: Path, name: str) -> StageRecord | None:
    path = record_path(records_dir, name)
    if not path.is_file():
        return None
    try:
        return StageRecord.from_dict(json.loads(path.read_text()))
    except (ValueError, TypeError) as e:
        raise ValueError(f"{path}: unreadable stage record ({e}); delete it to rerun the stage") from None


def write_record(records_dir: Path, record: StageRecord) -> None:
    path = record_path(records_dir, record.name)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(record.to_dict(), indent=1))
    os.replace(tmp, path)


class Stopwatch:
    def __init__(self):
        self.t0 = time.perf_counter()

    @property
    def seconds(self) -> float:
        return round(time.perf_counter() - self.t0, 1)
