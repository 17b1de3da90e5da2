import pytest

from rgg_ros.planner_factory import available_methods, make_planner
from rgg_ros.methods.registry import METHODS, SERVED, candidates_for, method_names, method_spec
from rgg_ros.planner_config import PlannerConfig, SamplerConfig

START, GOAL = [-1.0, -1.0, 0.0, 0.0], [1.0, 1.0]
FAST = SamplerConfig("ddim", 2)


def config(method, **flat):
    return PlannerConfig(method=method, sampler=FAST).with_flat(**flat)


@pytest.fixture(scope="module")
def gapped_bundle(tiny_bundle_with_gap):
    return tiny_bundle_with_gap


def test_every_method_names_a_module_with_a_builder():
    import importlib

    for name in method_names():
        spec = method_spec(name)
        assert callable(importlib.import_module(spec.module).build), spec.name
    assert "dg" in method_names() and "dg" not in METHODS   # the research baseline is a plugin
    assert set(SERVED) == {"diffuser", "rgg", "rgg+", "gap-rank", "batch-gap"}
    assert candidates_for("diffuser", 0) == 1 and candidates_for("rgg", 0) == 8 and candidates_for("rgg+", 3) == 3


def test_without_a_gap_predictor_only_the_methods_that_need_none(tiny_bundle):
    assert available_methods(tiny_bundle) == ["diffuser", "gap-rank", "batch-gap"]
    plan = make_planner(tiny_bundle, config("diffuser")).plan(START, GOAL)
    assert plan.method == "diffuser" and plan.predicted_gap is None and plan.attribution is None


def test_asking_for_a_method_that_cannot_be_built_names_the_problem(tiny_bundle):
    with pytest.raises(ValueError, match=r"'rgg\+' needs a gap predictor bundle.*available: diffuser"):
        make_planner(tiny_bundle, config("rgg+"))
    with pytest.raises(ValueError, match="unknown method 'rrt'"):
        method_spec("rrt")


def test_a_gap_predictor_beside_the_bundle_makes_rgg_available(gapped_bundle):
    assert available_methods(gapped_bundle) == ["diffuser", "rgg", "rgg+", "gap-rank", "batch-gap"]
    for method in ("diffuser", "rgg", "rgg+", "gap-rank"):
        plan = make_planner(gapped_bundle, config(method)).plan(START, GOAL, n_samples=2)
        assert plan.method == method
        assert plan.predicted_gap is not None and plan.attribution.shape == (len(plan.states) - 1,)
    with pytest.raises(ValueError, match="needs lambda > 0"):
        make_planner(gapped_bundle, config("rgg+", lambda_=0.0))


def test_gap_rank_carries_its_measured_gap_and_one_candidate_needs_no_ranking(tiny_bundle):
    plan = make_planner(tiny_bundle, config("gap-rank")).plan(START, GOAL, n_samples=2)
    assert plan.measured_gap is not None and plan.gap == plan.measured_gap
    assert make_planner(tiny_bundle, config("gap-rank")).plan(START, GOAL, n_samples=1).measured_gap is None
    planner = make_planner(tiny_bundle, config("batch-gap"))
    assert planner.plan(START, GOAL, n_samples=3).method == "batch-gap"


def test_explicit_gap_bundle_none_and_dataset_methods(tiny_bundle, gapped_bundle, tmp_path):
    from rgg_ros.guidance.gap_bundle import default_gap_bundle
    from sim_bridge.data.collect import collect_maze2d
    from sim_bridge.data.dataset_io import save_dataset

    plan = make_planner(tiny_bundle, config("rgg", tv_knots="free"),
                        gap_bundle=default_gap_bundle(str(gapped_bundle))).plan(START, GOAL, n_samples=2)
    assert plan.method == "rgg" and plan.predicted_gap is not None
    assert make_planner(gapped_bundle, config("diffuser"), gap_bundle=None).gap_predictor is None
    with pytest.raises(ValueError, match="needs a gap predictor bundle"):
        make_planner(gapped_bundle, config("rgg"), gap_bundle=None)
    arrays, _, params = collect_maze2d("maze2d-umaze", 2000, seed=0, progress=False)
    data = save_dataset(tmp_path, "maze2d-umaze", arrays, params)
    ranked = make_planner(tiny_bundle, config("knn"), data=data)
    assert ranked.method == "knn" and ranked.selection.ranker.score == "knn"


def test_the_config_reaches_the_guide(gapped_bundle):
    planner = make_planner(gapped_bundle, config("rgg", t_stopgrad=40, alpha=0.5))
    assert planner.guide.t_stopgrad == 40 and planner.guide.scale == 0.5 and planner.guide.lambda_ == 0.0
    plus = make_planner(gapped_bundle, config("rgg+", lambda_=2.0))
    assert plus.guide.lambda_ == 2.0


def test_sampler_steps_beyond_the_bundle_are_refused(tiny_bundle):
    with pytest.raises(ValueError, match="has 8 diffusion steps"):
        make_planner(tiny_bundle, PlannerConfig(method="diffuser", sampler=SamplerConfig("ddim", 9)))


def test_a_plugin_that_is_not_a_method_spec_is_refused_by_name(monkeypatch):
    from importlib.metadata import EntryPoint

    from rgg_ros.methods import registry

    fake = EntryPoint("bogus", "rgg_ros.methods.registry:PLUGIN_GROUP", registry.PLUGIN_GROUP)
    monkeypatch.setattr(registry, "entry_points", lambda group: [fake] if group == registry.PLUGIN_GROUP else [])
    assert "bogus" in method_names()
    with pytest.raises(ValueError, match="is not a MethodSpec named 'bogus'"):
        method_spec("bogus")
    with pytest.raises(ValueError, match="unknown method 'nope'; expected one of .*bogus"):
        method_spec("nope")
