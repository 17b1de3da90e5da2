import os

import torch

from rgg_ros.bench.control_step_bench import (LOW_LATENCY_CANDIDATES, LOW_LATENCY_STEPS, REFERENCE_CANDIDATES,
                                              bench_control_step, machine_description, reference_planner)
from rgg_ros.planner_factory import make_planner


def test_control_steps_are_timed_at_batch_1_and_at_each_methods_candidate_count(tiny_hopper_bundle, in_hopper_data_dir):
    rows = bench_control_step(tiny_hopper_bundle, repeats=1, include_reference=False)
    # hopper-medium is latency-bound: the reference guidance is timed beside the shipped one
    # and the shipped Diffuser run eagerly, for what the fast inference buys
    assert [r.name for r in rows] == ["shipped diffuser", "shipped gap-rank", "shipped batch-gap",
                                      "shipped diffuser, eager", "reference guidance diffuser", "low-latency diffuser"]
    for r in rows[:5]:
        assert r.candidates == 8 and set(r.latency_ms) == {1, 8} and all(v > 0 for v in r.latency_ms.values())
        assert r.sampler == "ddim-5"
    fast = rows[5]
    assert (fast.candidates, fast.sampler, set(fast.latency_ms)) == (LOW_LATENCY_CANDIDATES, f"ddim-{LOW_LATENCY_STEPS}", {1, 4})


def test_the_machine_is_named_with_its_cores_and_torch_threads():
    text = machine_description()
    assert f"{os.cpu_count()} cores" in text and f"{torch.get_num_threads()} thread" in text


def test_the_reference_planner_is_width_32_value_guided_ddpm_with_64_candidates(tiny_hopper_bundle, in_hopper_data_dir):
    ref = reference_planner(make_planner(tiny_hopper_bundle))
    assert ref.config.unet.dim == 32 and ref.n_samples == REFERENCE_CANDIDATES and ref.sampler.sampler == "ddpm"
    plan = ref.plan(ref.domain.episode_tasks(0, 1)[0].start, n_samples=1)
    assert plan.value is not None and plan.actions.shape == (8, 3)


def test_every_configuration_is_timed_in_the_same_rounds_after_its_warm_up(tiny_hopper_bundle, in_hopper_data_dir):
    from rgg_ros.bench.control_step_bench import WARM_UP_PLANS, time_steps

    order = []

    class Recorder:
        def __init__(self, name, inference):
            self.name, self.inference = name, inference

        def plan(self, start, seed, n_samples):
            order.append((self.name, n_samples, seed))

    a, b = Recorder("a", "fast"), Recorder("b", "eager")
    medians = time_steps([(a, 8, 2), (b, 1, 1)], start=None)
    assert len(medians) == 2 and all(m >= 0 for m in medians)
    warm = [("a", 8, s) for s in range(WARM_UP_PLANS)] + [("b", 1, 0)]   # an eager planner needs one
    assert order == warm + [("a", 8, WARM_UP_PLANS), ("b", 1, WARM_UP_PLANS), ("a", 8, WARM_UP_PLANS + 1)]
