import shutil

import numpy as np
import pytest
import torch

from rgg_ros.guidance.gap_predictor import GapPredictor
from rgg_ros.planner_factory import available_methods, make_planner, planner_from
from rgg_ros.methods.registry import VALUE_FUNCTION, method_spec
from rgg_ros.planner_config import PlannerConfig, SamplerConfig, SelectionConfig

FAST = SamplerConfig("ddim", 2)


def config(method, n=4, **flat):
    return PlannerConfig(method=method, sampler=FAST, selection=SelectionConfig(n_samples=n)).with_flat(**flat)


def start(planner):
    return np.asarray(planner.normalizer.mean[planner.config.action_dim:])   # the data's mean state


def test_the_registry_says_which_methods_need_a_value_function_on_a_value_domain():
    assert VALUE_FUNCTION in method_spec("diffuser").needs_on(True)
    assert VALUE_FUNCTION not in method_spec("diffuser").needs_on(False)
    assert VALUE_FUNCTION in method_spec("rgg+").needs_on(True) and VALUE_FUNCTION not in method_spec("gap-rank").needs_on(True)


def test_diffuser_on_a_value_domain_is_value_guided_and_keeps_the_highest_j(tiny_hopper_bundle, in_hopper_data_dir):
    assert available_methods(tiny_hopper_bundle) == ["diffuser", "gap-rank", "batch-gap"]
    planner = make_planner(tiny_hopper_bundle, config("diffuser"))
    assert planner.guide is not None and planner.value_bundle_id
    plan = planner.plan(start(planner), seed=3, keep_candidates=True)
    assert plan.states.shape == (8, 11) and plan.actions.shape == (8, 3) and plan.candidates.shape == (4, 8, 14)
    x = torch.from_numpy(planner.normalizer.normalize(plan.candidates.astype(np.float32)))
    values = planner.value_function(x, torch.zeros(4, dtype=torch.long)).numpy()
    assert plan.value == pytest.approx(values.max(), rel=1e-4)
    unguided = make_planner(tiny_hopper_bundle, config("diffuser", alpha=0.0)).plan(start(planner), seed=3)
    assert not np.allclose(unguided.states, plan.states)          # the gradient moved the plans


def test_without_a_value_function_the_value_guided_methods_are_refused(tiny_hopper_bundle, tmp_path, in_hopper_data_dir):
    bare = tmp_path / "bare"
    shutil.copytree(tiny_hopper_bundle, bare)
    assert available_methods(bare) == ["gap-rank", "batch-gap"]
    with pytest.raises(ValueError, match="value-guided and needs a value function.*rgg train value"):
        make_planner(bare, config("diffuser"))
    ranked = make_planner(bare, config("gap-rank", n=2))
    assert ranked.plan(start(ranked)).value is None


def test_rgg_on_a_value_domain_guides_by_j_minus_beta_g_and_keeps_its_best(tiny_hopper_bundle, in_hopper_data_dir):
    base = make_planner(tiny_hopper_bundle, config("diffuser"))
    torch.manual_seed(0)
    gap = GapPredictor(base.diffusion.model).eval().requires_grad_(False)
    rgg = planner_from(base, config("rgg", beta=2.0), gap_predictor=gap)
    x = torch.randn(3, 8, 14)
    t = torch.full((3,), 4)
    values, grad = rgg.guide.gradients(x, {}, t)
    xg = x.clone().requires_grad_(True)
    objective = base.value_function(xg, t) - 2.0 * gap(xg, t)
    torch.testing.assert_close(values, objective.detach())
    torch.testing.assert_close(grad, torch.autograd.grad(objective.sum(), xg)[0])
    plan = rgg.plan(start(base), seed=1, keep_candidates=True)
    xs = torch.from_numpy(base.normalizer.normalize(plan.candidates.astype(np.float32)))
    t0 = torch.zeros(4, dtype=torch.long)
    best = (base.value_function(xs, t0) - 2.0 * gap(xs, t0)).numpy()
    assert plan.value - 2.0 * plan.predicted_gap == pytest.approx(best.max(), rel=1e-4, abs=1e-4)
    plus = planner_from(base, config("rgg+", lambda_=0.1, attribution="deeplift"), gap_predictor=gap)
    assert plus.plan(start(base), seed=1).attribution.shape == (7,)


def test_fast_and_eager_inference_draw_the_same_plans(tiny_hopper_bundle, in_hopper_data_dir):
    eager = make_planner(tiny_hopper_bundle, config("diffuser"), inference="eager")
    fast = make_planner(tiny_hopper_bundle, config("diffuser"))      # auto: fast, a plan every control step
    assert (fast.inference, eager.inference) == ("fast", "eager")
    for seed in range(4):     # from the third plan on every network runs traced
        a, b = eager.plan(start(eager), seed=seed), fast.plan(start(fast), seed=seed)
        np.testing.assert_allclose(b.states, a.states, rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(b.actions, a.actions, rtol=1e-4, atol=1e-4)
        assert b.value == pytest.approx(a.value, rel=1e-4, abs=1e-4)
    with pytest.raises(ValueError, match="unknown inference mode 'jit'; expected one of auto, fast, eager"):
        make_planner(tiny_hopper_bundle, config("diffuser"), inference="jit")


def test_candidate_gaps_are_predicted_only_for_a_method_that_picks_by_them(tiny_hopper_bundle, in_hopper_data_dir):
    base = make_planner(tiny_hopper_bundle, config("diffuser"))
    torch.manual_seed(0)
    gap = GapPredictor(base.diffusion.model).eval().requires_grad_(False)
    for method, reads in (("diffuser", False), ("rgg", True)):
        planner = planner_from(base, config(method), gap_predictor=gap)
        batches = []
        planner.predict_gaps = lambda x, real=planner.predict_gaps: batches.append(len(x)) or real(x)
        plan = planner.plan(start(base), seed=0)
        assert batches == ([4] if reads else [])
        # the served plan carries its own gap and attribution either way
        assert plan.predicted_gap is not None and plan.attribution.shape == (7,)
