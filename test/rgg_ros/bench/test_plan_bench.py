"""The plan benchmark's rows (not its timings: speed is what the command itself reports)."""
from rgg_ros.bench.plan_bench import bench_plan


def test_bench_rows_include_diffuser_and_gap_rank_at_every_batch(tiny_bundle):
    rows = bench_plan(tiny_bundle, batches=(1, 2), repeats=1, fast_steps=2, include_paper=False)
    names = {(r.name, r.sampler) for r in rows}
    assert ("shipped diffuser", "ddim-2") in names and ("shipped gap-rank", "ddim-2") in names
    assert ("shipped batch-gap", "ddim-2") in names
    assert all(set(r.latency_ms) == {1, 2} and min(r.latency_ms.values()) > 0 for r in rows)
