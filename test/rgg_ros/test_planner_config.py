import pytest

from rgg_ros.planner_config import (MAX_SAMPLES, GuidanceConfig, PlannerConfig, SamplerConfig, SelectionConfig,
                                    flat_defaults)


def test_round_trip_through_a_dict():
    cfg = PlannerConfig(method="rgg+", sampler=SamplerConfig("ddpm", 0), guidance=GuidanceConfig(alpha=0.05),
                        selection=SelectionConfig(n_samples=4, max_replans=2, on_rejection="refuse"))
    assert PlannerConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="unknown guidance keys: lam"):
        PlannerConfig.from_dict({"guidance": {"lam": 1.0}})


def test_flat_names_are_the_ones_nodes_and_commands_use():
    cfg = PlannerConfig().with_flat(method="rgg", n_steps=4, alpha=1.5, lambda_=2.0, n_samples=3, max_replans=1)
    assert (cfg.method, cfg.sampler.n_steps, cfg.guidance.alpha, cfg.guidance.lambda_) == ("rgg", 4, 1.5, 2.0)
    assert cfg.selection.n_samples == 3 and cfg.selection.max_replans == 1
    assert set(flat_defaults()) >= {"method", "sampler", "n_steps", "alpha", "lambda_", "gap_threshold"}
    with pytest.raises(ValueError, match="unknown planner settings: lam"):
        PlannerConfig().with_flat(lam=1.0)


def test_defaults_are_the_evaluated_best():
    cfg = PlannerConfig()
    assert cfg.method == "gap-rank" and cfg.sampler == SamplerConfig("ddim", 8) and cfg.guidance.alpha == 2.0


@pytest.mark.parametrize("make, message", [
    (lambda: GuidanceConfig(alpha=-1.0), "alpha must be a finite number >= 0"),
    (lambda: GuidanceConfig(lambda_=float("nan")), "lambda must be"),
    (lambda: GuidanceConfig(attribution="lime"), "unknown attribution 'lime'"),
    (lambda: GuidanceConfig(tv_mode="second_order"), "unknown tv_mode"),
    (lambda: GuidanceConfig(t_stopgrad=-1), "t_stopgrad must be an integer"),
    (lambda: SelectionConfig(n_samples=MAX_SAMPLES + 1), "n_samples must be an integer"),
    (lambda: SelectionConfig(gap_threshold=-0.5), "gap_threshold must be a finite number >= 0"),
    (lambda: SelectionConfig(on_rejection="ignore"), "unknown on_rejection"),
    (lambda: SamplerConfig("ddpm", 8), "needs sampler 'ddim'"),
    (lambda: SamplerConfig("ddim", True), "n_steps must be an integer"),
])
def test_every_field_is_validated(make, message):
    with pytest.raises(ValueError, match=message):
        make()


@pytest.mark.parametrize("field, value", [("stride", 0), ("horizon", -4), ("observation_dim", 0), ("action_dim", -1)])
def test_a_model_config_refuses_sizes_out_of_range_by_name(field, value):
    from rgg_ros.model_config import DiffuserConfig

    with pytest.raises(ValueError, match=f"{field} must be an integer"):
        DiffuserConfig(**({"env": "maze2d-umaze", "horizon": 8, "stride": 4} | {field: value}))
