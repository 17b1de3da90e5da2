"""A foreign dataset (``minari:`` or ``d4rl:``) as the npz every command reads."""
from __future__ import annotations

from pathlib import Path

from rgg_ros.datasets.imported import (DEFAULT_IMPORT_DIR, ResolvedDataset, conversion_path, is_current,
                                       write_conversion)
from rgg_ros.datasets.source import D4RL, MINARI, DatasetSource


def resolve_foreign(source: DatasetSource, env: str | None = None,
                    root: str | Path = DEFAULT_IMPORT_DIR, log=None) -> ResolvedDataset:
    """The npz conversion of ``source`` under ``root`` (written when absent or out of date) and the
    env it is for (``env``, where given, must agree). ``log``: told when a conversion is written."""
    from sim_bridge.data.dataset_io import DatasetError

    if source.kind == MINARI:
        from rgg_ros.datasets import minari_reader

        header, opened = minari_reader.read_header(source.location, env)

        def read():
            return minari_reader.read_rows(header, opened)
    elif source.kind == D4RL:
        from rgg_ros.datasets import d4rl_reader

        header = d4rl_reader.read_header(source.location, env)

        def read():
            return d4rl_reader.read_rows(header)
    else:
        raise ValueError(f"{source}: not a foreign dataset (minari: or d4rl:)")
    path = conversion_path(header, root)
    if not is_current(path, header):
        try:
            write_conversion(header, read(), root)
        except DatasetError as e:   # the layout check of our npz writer, e.g. NaN in an array
            raise ValueError(f"{source}: {e}") from None
        if log is not None:
            log(f"{source}: converted for {header.env} into {path}")
    return ResolvedDataset(path, header.env, source, header.reference)
