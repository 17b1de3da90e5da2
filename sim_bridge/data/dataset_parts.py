"""A dataset kept as parts under a file-size cap, and joined back into the npz it was.

A dataset that no command regenerates (a SAC run's replay buffer: the run is not bit-reproducible)
must be committed to continue work on another machine, and a repository caps its files' size.
``split`` writes its rows in order into compressed parts of at most ``max_bytes`` each, with
``next_observations`` kept only where it is not the next row's observation (an episode's last
row), which halves the bytes; ``join`` rebuilds every array and refuses a result whose content
hash is not the sidecar's.

    python -m sim_bridge.data.dataset_parts split data/walker2d-medium-replay.npz DIR [--max-mb 14]
    python -m sim_bridge.data.dataset_parts join DIR data/walker2d-medium-replay.npz
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from sim_bridge.data.dataset_io import DatasetError, _atomic_write_bytes, content_hash, read_sidecar

INDEX_NAME = "parts.json"
SIDECAR_NAME = "dataset.json"               # the dataset's own sidecar, copied unchanged
EPISODE_ENDS_NAME = "next_observations.npz"  # the next_observations no row's successor holds
DEFAULT_MAX_MB = 14.0                       # under a 15 MB cap, with room for the zip's headers
NEXT, OBS = "next_observations", "observations"


def episode_ends(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """Rows whose next observation is not the next row's observation (and the last row)."""
    obs, nxt = arrays[OBS], arrays[NEXT]
    ends = np.ones(len(obs), bool)
    ends[:-1] = np.any(nxt[:-1] != obs[1:], axis=tuple(range(1, obs.ndim)))
    return np.flatnonzero(ends)


def _copy(src: Path, dst: Path) -> None:
    _atomic_write_bytes(dst, lambda f: f.write(src.read_bytes()))


def split(npz: str | Path, out_dir: str | Path, max_bytes: int = int(DEFAULT_MAX_MB * 2**20)) -> list[Path]:
    """Write ``npz`` (verified against its sidecar) as parts under ``out_dir``; returns the files."""
    npz, out = Path(npz), Path(out_dir)
    meta = read_sidecar(npz.with_suffix(".json"))
    with np.load(npz, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    if content_hash(arrays) != meta["content_sha256"]:
        raise DatasetError(f"{npz}: content hash does not match its sidecar's; not splitting a damaged dataset")
    rows = {k: v for k, v in arrays.items() if k != NEXT}
    n = len(arrays[OBS])
    out.mkdir(parents=True, exist_ok=True)
    written = []
    if NEXT in arrays:
        ends = episode_ends(arrays)
        _atomic_write_bytes(out / EPISODE_ENDS_NAME,
                            lambda f: np.savez_compressed(f, rows=ends, values=arrays[NEXT][ends]))
        written.append(out / EPISODE_ENDS_NAME)
    row_bytes = sum(v[:1].nbytes for v in rows.values())
    # compression gains little on float rows, so parts are sized by raw bytes
    per_part = max(1, max_bytes // max(row_bytes, 1))
    names = []
    for k, start in enumerate(range(0, n, per_part)):
        name = f"part{k:03d}.npz"
        chunk = {key: v[start:start + per_part] for key, v in rows.items()}
        _atomic_write_bytes(out / name, lambda f, c=chunk: np.savez_compressed(f, **c))
        names.append(name)
        written.append(out / name)
    _copy(npz.with_suffix(".json"), out / SIDECAR_NAME)
    index = {"dataset": npz.name, "rows": int(n), "parts": names, "episode_ends": NEXT in arrays,
             "content_sha256": meta["content_sha256"]}
    _atomic_write_bytes(out / INDEX_NAME, lambda f: f.write(json.dumps(index, indent=2).encode()))
    for stale in out.glob("part*.npz"):
        if stale.name not in names:
            stale.unlink()
    return written + [out / SIDECAR_NAME, out / INDEX_NAME]


def join(parts_dir: str | Path, npz: str | Path) -> Path:
    """Rebuild the dataset at ``npz`` (and its sidecar) from ``parts_dir``; refused unless its
    content hash is the sidecar's."""
    src, npz = Path(parts_dir), Path(npz)
    try:
        index = json.loads((src / INDEX_NAME).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise DatasetError(f"{src}: no readable {INDEX_NAME} ({e})") from None
    meta = read_sidecar(src / SIDECAR_NAME)
    pieces = []
    for name in index["parts"]:
        if not (src / name).is_file():
            raise DatasetError(f"{src / name}: a part the index names is missing")
        with np.load(src / name, allow_pickle=False) as f:
            pieces.append({k: f[k] for k in f.files})
    arrays = {k: np.concatenate([p[k] for p in pieces]) for k in pieces[0]}
    if index["episode_ends"]:
        with np.load(src / EPISODE_ENDS_NAME, allow_pickle=False) as f:
            ends, values = f["rows"], f["values"]
        nxt = np.empty_like(arrays[OBS])
        nxt[:-1] = arrays[OBS][1:]
        nxt[ends] = values
        arrays[NEXT] = nxt
    if len(arrays[OBS]) != index["rows"] or content_hash(arrays) != meta["content_sha256"]:
        raise DatasetError(f"{src}: the joined parts do not hash as the sidecar says "
                           f"({len(arrays[OBS])} of {index['rows']} rows): a part is missing or edited")
    npz.parent.mkdir(parents=True, exist_ok=True)
    _atomic_write_bytes(npz, lambda f: np.savez(f, **arrays))
    _copy(src / SIDECAR_NAME, npz.with_suffix(".json"))
    return npz


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim_bridge.data.dataset_parts", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("split", help="write a dataset as parts")
    s.add_argument("npz")
    s.add_argument("out_dir")
    s.add_argument("--max-mb", type=float, default=DEFAULT_MAX_MB)
    j = sub.add_parser("join", help="rebuild a dataset from its parts")
    j.add_argument("parts_dir")
    j.add_argument("npz")
    args = p.parse_args(argv)
    try:
        if args.cmd == "split":
            files = split(args.npz, args.out_dir, int(args.max_mb * 2**20))
            print("\n".join(f"{f} ({f.stat().st_size / 2**20:.1f} MB)" for f in files))
        else:
            print(f"wrote {join(args.parts_dir, args.npz)}")
    except DatasetError as e:
        print(f"error: {e}")
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
