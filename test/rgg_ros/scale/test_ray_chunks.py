"""The chunk fan-out: serial without Ray, the same results on 2 Ray workers, a killed worker's
chunk rerun and delivered once."""
import os
import signal
import sys

import pytest

from rgg_ros.scale.ray_chunks import ChunkRunner, ScaleConfig


def _square(context, job):
    return context["offset"] + job * job


def _setup(spec):
    return {"offset": spec}


def test_serial_runs_in_process_in_order():
    seen = []
    out = ChunkRunner().map(_square, range(4), context={"offset": 1}, on_result=lambda i, r: seen.append(i),
                            progress=False)
    assert out == [1, 2, 5, 10] and seen == [0, 1, 2, 3]


def test_bad_scale_settings_are_refused_by_flag():
    with pytest.raises(ValueError, match="--workers"):
        ScaleConfig(workers=-1)
    with pytest.raises(ValueError, match="setup"):
        ChunkRunner(ScaleConfig(workers=2))


def test_two_workers_give_the_serial_results_and_a_killed_worker_is_rerun(tmp_path, ray_local):
    ray_local.cloudpickle.register_pickle_by_value(sys.modules[__name__])   # workers cannot import test/
    marker_dir = str(tmp_path)

    def flaky(context, job):
        # first attempt at job 2: the worker process dies mid-chunk (as if killed or out of memory)
        marker = os.path.join(marker_dir, f"attempt-{job}")
        if job == 2 and not os.path.exists(marker):
            open(marker, "w").close()
            os.kill(os.getpid(), signal.SIGKILL)
        return context["offset"] + job * job

    written = []
    runner = ChunkRunner(ScaleConfig(workers=2), setup=_setup, spec=1)
    out = runner.map(flaky, range(5), on_result=lambda i, r: written.append(i), progress=False)
    assert out == [1, 2, 5, 10, 17]
    assert sorted(written) == [0, 1, 2, 3, 4]          # every chunk delivered exactly once
    assert os.path.exists(os.path.join(marker_dir, "attempt-2"))   # the kill really happened
    assert ChunkRunner().map(_square, range(5), context={"offset": 1}, progress=False) == out


def test_ray_is_imported_inside_functions_only():
    """Commands without --workers / --ray-address never import Ray: no module imports it at load time."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[3]
    found = []
    for f in sorted((root / "rgg_ros").rglob("*.py")) + sorted((root / "sim_bridge").rglob("*.py")):
        for node in ast.parse(f.read_text()).body:   # module level only
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            if any(n == "ray" or n.startswith("ray.") for n in names):
                found.append(str(f.relative_to(root)))
    assert found == []


def test_the_bench_table_puts_1_and_2_workers_side_by_side():
    from rgg_ros.bench.scale_bench import ScaleBench, ScaleRow, format_table

    rows = [ScaleRow("serial (no Ray)", 0, label_s=10, eval_s=4), ScaleRow("1 worker", 1, 4.0, 2.0, 10, 4),
            ScaleRow("2 workers", 2, 4.0, 3.0, 5, 2)]
    text = format_table(ScaleBench(100, 10, 40, 5, rows, 0.3, 1.0, 2000, 0.1, 1.2, (1.0, 1.0, 1.0)), "rgg bench scale")
    assert text.startswith("$ rgg bench scale")
    line = next(x for x in text.splitlines() if x.startswith("labels / hour (100 plans)"))
    assert line.split()[-2:] == ["2.00x", "2.00x"] and "36,000" in line and "72,000" in line
