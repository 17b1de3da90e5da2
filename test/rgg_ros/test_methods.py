
import pytest

from rgg_ros.methods import (MAX_SAMPLES, MethodParams, available_methods, best_method, make_planner,
                             requestable_methods, sampler_config)
from rgg_ros.planner import SamplerConfig

START, GOAL = [-1.0, -1.0, 0.0, 0.0], [1.0, 1.0]


@pytest.fixture(scope="module")
def gapped_bundle(tiny_bundle_with_gap):
    return tiny_bundle_with_gap


def test_only_diffuser_without_a_gap_predictor(tiny_bundle):
    assert available_methods(tiny_bundle) == ["diffuser"]
    assert best_method(tiny_bundle) == "diffuser"
    planner = make_planner(tiny_bundle, "diffuser", SamplerConfig("ddim", 2), alpha=0.1, lambda_=1.0)
    plan = planner.plan(START, GOAL)
    assert plan.method == "diffuser" and plan.predicted_gap is None and plan.attribution is None


def test_asking_for_a_missing_method_names_the_available_ones(tiny_bundle):
    with pytest.raises(ValueError, match=r"'rgg\+' is not available .*available: diffuser, gap-rank, batch-gap$"):
        make_planner(tiny_bundle, "rgg+")
    with pytest.raises(ValueError, match="unknown method 'rrt'"):
        make_planner(tiny_bundle, "rrt")


def test_a_gap_predictor_beside_the_bundle_makes_rgg_available(gapped_bundle):
    assert available_methods(gapped_bundle) == ["diffuser", "rgg", "rgg+"]
    assert best_method(gapped_bundle) == "rgg+"
    sampler = SamplerConfig("ddim", 2)
    for method in ("diffuser", "rgg", "rgg+"):
        plan = make_planner(gapped_bundle, method, sampler).plan(START, GOAL, n_samples=2)
        assert plan.method == method
        assert plan.predicted_gap is not None and plan.attribution.shape == (len(plan.states) - 1,)
    with pytest.raises(ValueError, match="needs lambda > 0"):
        make_planner(gapped_bundle, "rgg+", sampler, lambda_=0.0)


def test_gap_rank_is_available_on_request_for_any_bundle(tiny_bundle, gapped_bundle):
    sampler = SamplerConfig("ddim", 2)
    plain = make_planner(tiny_bundle, "gap-rank", sampler).plan(START, GOAL, n_samples=2)
    assert plain.method == "gap-rank" and plain.predicted_gap is None
    gapped = make_planner(gapped_bundle, "gap-rank", sampler).plan(START, GOAL, n_samples=2)
    assert gapped.predicted_gap is not None          # a predictor beside the bundle still scores it
    assert best_method(gapped_bundle) == "rgg+" and "gap-rank" not in available_methods(gapped_bundle)


@pytest.mark.parametrize("params, message", [
    ({"alpha": -1.0}, "alpha must be a finite number >= 0"),
    ({"lambda_": float("nan")}, "lambda must be"),
    ({"attribution": "lime"}, "unknown attribution 'lime'"),
    ({"n_samples": MAX_SAMPLES + 1}, "n_samples must be an integer"),
    ({"gap_threshold": -0.5}, "gap_threshold must be a finite number >= 0"),
])
def test_method_parameters_are_validated(params, message):
    with pytest.raises(ValueError, match=message):
        MethodParams(**params)


def test_samples_default_per_method():
    assert MethodParams().samples_for("diffuser") == 1 and MethodParams().samples_for("rgg") == 8
    assert MethodParams(n_samples=3).samples_for("rgg+") == 3


def test_sampler_settings_as_nodes_spell_them(tiny_bundle):
    assert sampler_config("ddim", 0) == SamplerConfig("ddim", None)
    assert sampler_config("ddim", 8) == SamplerConfig("ddim", 8)
    with pytest.raises(ValueError, match="needs sampler 'ddim'"):
        sampler_config("ddpm", 8)
    with pytest.raises(ValueError, match="has 8 diffusion steps"):
        make_planner(tiny_bundle, "diffuser", sampler_config("ddim", 9))


def test_explicit_gap_bundle_none_and_command_only_methods(tiny_bundle, gapped_bundle, tmp_path):
    from rgg_ros.guidance.gap_bundle import default_gap_bundle
    from sim_bridge.data.collect import collect_maze2d
    from sim_bridge.data.dataset_io import save_dataset

    sampler = SamplerConfig("ddim", 2)
    # a gap bundle named explicitly makes RGG available beside a bundle that has none of its own
    plan = make_planner(tiny_bundle, "rgg", sampler, gap_bundle=default_gap_bundle(str(gapped_bundle)),
                        tv_knots="free").plan(START, GOAL, n_samples=2)
    assert plan.method == "rgg" and plan.predicted_gap is not None
    assert make_planner(gapped_bundle, "diffuser", sampler, gap_bundle=None).gap_predictor is None
    with pytest.raises(ValueError, match="needs a gap predictor bundle"):
        make_planner(gapped_bundle, "rgg", sampler, gap_bundle=None)
    arrays, _, params = collect_maze2d("maze2d-umaze", 2000, seed=0, progress=False)
    data = save_dataset(tmp_path, "maze2d-umaze", arrays, params)
    ranked = make_planner(tiny_bundle, "knn", sampler, data=data)
    assert ranked.method == "knn" and ranked.ranker.score == "knn"
    with pytest.raises(ValueError, match="tv_mode must be one of"):
        MethodParams(tv_mode="second_order")


def test_batch_gap_is_available_on_request_and_never_picked_as_best(tiny_bundle, gapped_bundle):
    plan = make_planner(tiny_bundle, "batch-gap", SamplerConfig("ddim", 2)).plan(START, GOAL, n_samples=3)
    assert plan.method == "batch-gap" and plan.predicted_gap is None
    assert "batch-gap" in requestable_methods(tiny_bundle) and best_method(gapped_bundle) == "rgg+"


def test_t_stopgrad_reaches_the_guide_and_is_checked(gapped_bundle):
    planner = make_planner(gapped_bundle, "rgg", SamplerConfig("ddim", 2), t_stopgrad=40)
    assert planner.guide.t_stopgrad == 40
    with pytest.raises(ValueError, match="t_stopgrad must be an integer >= 0"):
        MethodParams(t_stopgrad=-1)
