import pytest

from rgg_ros.diffusion.guide_push import guide_push, push_matched_alpha, sampler_timesteps
from rgg_ros.diffusion.schedule import NoiseSchedule, cosine_beta_schedule


def test_the_push_sums_the_posterior_variance_of_the_guided_steps_only():
    var = NoiseSchedule(cosine_beta_schedule(20)).posterior_variance
    steps = sampler_timesteps(20, 5)
    assert steps == [19, 14, 10, 5, 0]
    # t_stopgrad 2 and 4 leave out the same step (t = 0) under DDIM-5: the same push
    assert guide_push(20, steps, 2, 2) == guide_push(20, steps, 4, 2) == pytest.approx(
        2 * float(var[19] + var[14] + var[10] + var[5]))
    assert guide_push(20, sampler_timesteps(20, None), 4, 1) < guide_push(20, sampler_timesteps(20, None), 2, 1)


def test_a_push_matched_alpha_pushes_as_far_as_the_reference():
    alpha = push_matched_alpha(0.02, 1000, 64, 8)
    assert alpha == pytest.approx(0.02 * 8.86, rel=0.01)       # DDIM-8 over T 64 pushes 8.9x less
    assert alpha * guide_push(64, sampler_timesteps(64, 8), 2, 2) == pytest.approx(
        0.02 * guide_push(1000, sampler_timesteps(1000, None), 2, 2))
    assert push_matched_alpha(0.1, 20, 20, None) == pytest.approx(0.1)   # the reference sampler itself


def test_stacking_guides_at_the_push_matched_alpha_unless_told_the_papers():
    from rgg_ros.domains import domain_for

    d = domain_for("kuka-stacking")
    assert d.planner_defaults("rgg").guidance.alpha == pytest.approx(push_matched_alpha(0.02, 1000, 64, 8))
    assert d.planner_defaults("rgg", alpha_scaling="paper").guidance.alpha == 0.02
    with pytest.raises(ValueError, match="alpha_scaling"):
        d.planner_defaults("rgg", alpha_scaling="double")
