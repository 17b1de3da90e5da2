import numpy as np
import pytest

from rgg_ros.domains import PlanningInputError, domain_for
from rgg_ros.domains.dynamics_check import THRESHOLD_FRACTION, dynamic_error
from rgg_ros.domains.locomotion import LocomotionDomain
from rgg_ros.planner_factory import make_planner
from rgg_ros.planner_config import PlannerConfig, SamplerConfig, SelectionConfig
from sim_bridge.data.locomotion_datasets import load_locomotion_dataset


def test_each_robot_names_its_channels_and_plans_from_its_start_only():
    for env, (obs, act) in {"hopper-medium": (11, 3), "walker2d-medium-replay": (17, 6),
                            "halfcheetah-medium-expert": (17, 6)}.items():
        d = domain_for(env)
        assert isinstance(d, LocomotionDomain) and d.closed_loop and d.value_guided and not d.has_goal
        assert (d.layout.observation_dim, len(d.layout.actions)) == (obs, act)
        assert d.layout.observations[:2] == ("root_z", "root_angle") and d.condition_knots(32) == {"start": 0}
    assert domain_for("hopper-medium").default_episodes == 15
    with pytest.raises(ValueError, match="unknown locomotion dataset 'hopper-expertish'; known: hopper-medium"):
        domain_for("hopper-expertish")


def test_starts_are_checked_and_goals_refused():
    d = domain_for("hopper-medium")
    with pytest.raises(PlanningInputError, match="start must have 11 values"):
        d.check_start(np.zeros(4))
    with pytest.raises(PlanningInputError, match="NaN"):
        d.check_start([np.nan] * 11)
    with pytest.raises(PlanningInputError, match="take no goal"):
        d.check_goal([1.0, 2.0])
    assert d.check_goal(None) is None


def test_a_joint_beyond_its_soft_limit_is_refused_naming_it():
    d = domain_for("hopper-medium")
    state = np.zeros(11)
    state[0] = 1.25
    assert d.check_start(state).shape == (11,)
    state[2] = 3.0          # thigh: [-2.618, 0] rad
    with pytest.raises(PlanningInputError, match=r"thigh = 3.000 rad is outside its limits \[-2.618, 0.000\]"):
        d.check_start(state)


def test_planner_defaults_are_the_reference_value_guidance():
    hop = domain_for("hopper-medium").planner_defaults(latency_bound=False)
    cheetah = domain_for("halfcheetah-medium").planner_defaults()
    assert hop.method == "diffuser"
    assert (hop.guidance.alpha, hop.guidance.t_stopgrad, hop.guidance.n_guide_steps) == (0.1, 2, 2)
    assert cheetah.guidance.n_guide_steps == 2
    assert (cheetah.guidance.alpha, cheetah.guidance.t_stopgrad) == (0.001, 4)
    assert domain_for("halfcheetah-medium").training_defaults()["horizon"] == 4
    hme = domain_for("hopper-medium-expert").planner_defaults()
    assert (hme.guidance.alpha, hme.guidance.t_stopgrad) == (1e-4, 4)


def test_a_latency_bound_dataset_guides_the_methods_with_a_target_once_at_twice_the_scale():
    for method in (None, "diffuser", "rgg+"):
        shipped = domain_for("hopper-medium").planner_defaults(method)
        reference = domain_for("hopper-medium").planner_defaults(method, latency_bound=False)
        assert (shipped.guidance.n_guide_steps, shipped.guidance.alpha) == (1, 2 * reference.guidance.alpha)
        assert shipped.sampler == reference.sampler and shipped.selection == reference.selection
    # RGG+ keeps the official first-order TV gradient (no second backward pass to save)
    assert domain_for("hopper-medium").planner_defaults("rgg+").guidance.tv_mode == "first_order"
    # RGG has no target and keeps the reference's two guide steps
    rgg = domain_for("hopper-medium").planner_defaults("rgg").guidance
    assert (rgg.n_guide_steps, rgg.alpha) == (2, 0.1)
    # other datasets keep the reference guidance unless asked
    assert domain_for("walker2d-medium-replay").planner_defaults().guidance.n_guide_steps == 2
    assert domain_for("walker2d-medium-replay").planner_defaults(latency_bound=True).guidance.n_guide_steps == 1


def test_rgg_takes_its_own_row_of_settings_per_dataset():
    rgg = domain_for("hopper-medium").planner_defaults("rgg+", latency_bound=False)
    assert rgg.method == "rgg+"
    g = rgg.guidance
    assert (g.alpha, g.t_stopgrad, g.beta, g.attribution, g.lambda_) == (0.1, 2, 1.0, "saliency", 0.1)
    assert g.tv_mode == "first_order"   # the official code's: with saliency, RGG+ guides as RGG and picks by G + lambda TV
    w = domain_for("walker2d-medium").planner_defaults("rgg").guidance
    # the official code's DeepLift: captum's, gradient x input on a Mish network
    assert (w.alpha, w.beta, w.attribution, w.tv_mode) == (0.01, 10.0, "deeplift_captum", "first_order")
    # Diffuser on the same dataset keeps Diffuser's value-guide scale
    assert domain_for("walker2d-medium").planner_defaults("diffuser").guidance.alpha == 0.1
    # the measured deviation: walker2d-medium-replay and -medium-expert guide every method at 0.01
    for env in ("walker2d-medium-replay", "walker2d-medium-expert"):
        assert {domain_for(env).planner_defaults(m).guidance.alpha for m in ("diffuser", "rgg", "rgg+")} == {0.01}


def test_the_dynamics_check_passes_real_transitions_and_flags_a_teleport(in_hopper_data_dir):
    d = domain_for("hopper-medium")
    a, _ = load_locomotion_dataset("data/hopper-medium.npz")
    scale = d.dynamics
    assert scale.threshold == pytest.approx(THRESHOLD_FRACTION * scale.median_step) and scale.threshold > 0
    assert scale.noise_median < 1e-4 < scale.threshold      # the simulator reproduces the data
    ep = slice(0, 6)    # the first rows: one episode, a real trajectory
    states, actions = a["observations"][ep].astype(float), a["actions"][ep].astype(float)
    assert not d.infeasible_transitions(states, actions).any()
    bent = states.copy()
    bent[3, 0] += 10 * scale.std[0]          # knot 3 lifted by ten standard deviations of the height
    flags = d.check_plan(bent, actions)
    assert flags.tolist() == [False, False, True, True, False]   # into and out of the lifted knot
    judged, errors = d.judge_plan(bent, actions)      # one simulation, the same flags and their errors
    assert judged.tolist() == flags.tolist() and errors.shape == (5,) and errors[2] > scale.threshold
    with pytest.raises(ValueError, match="needs the planned actions"):
        d.infeasible_transitions(states)
    ex = d.execution(states, 1, actions)
    np.testing.assert_array_equal(ex.actions, actions)
    assert dynamic_error(states[1], states[1], scale.std) == 0.0


def test_closed_loop_replans_every_step_and_records_the_protocol(tiny_hopper_bundle, in_hopper_data_dir):
    cfg = PlannerConfig(method="diffuser", sampler=SamplerConfig("ddim", 2), selection=SelectionConfig(n_samples=2))
    planner = make_planner(tiny_hopper_bundle, cfg)
    calls = []
    plan_batch = planner.plan_batch

    def counting(starts, goals=None, **kw):
        calls.append(len(starts))
        return plan_batch(starts, goals, **kw)

    planner.plan_batch = counting
    d = planner.domain
    tasks = d.episode_tasks(0, 2)
    assert [t.seed for t in tasks] == [0, 1] and tasks[0].goal is None
    records = d.run_closed_loop(planner, tasks, seed=0, max_steps=4)
    assert len(records) == 2 and calls[0] == 2 and len(calls) <= 4   # one batch per control step
    for r in records:
        assert 1 <= r["steps"] <= 4 and r["dynamic_error"] >= 0 and r["mean_value"] is not None
        assert r["score"] == pytest.approx(d.normalized_score(r["return"]))
        assert 0.0 <= r["infeasible_plan_rate"] <= 1.0 and r["fell"] in (True, False)
    again = d.run_closed_loop(make_planner(tiny_hopper_bundle, cfg), tasks, seed=0, max_steps=4)
    assert [r["return"] for r in again] == [r["return"] for r in records]   # reproducible


@pytest.mark.parametrize("env, z", [("hopper-medium", 0.0), ("walker2d-medium", 0.01), ("halfcheetah-medium", -0.7)])
def test_a_torso_inside_the_floor_is_refused(env, z):
    d = domain_for(env)
    state = np.zeros(d.layout.observation_dim)      # all zeros: root_z 0 is inside the floor but for HalfCheetah
    state[0] = z
    with pytest.raises(PlanningInputError, match=r"root_z = .* puts the torso inside the floor"):
        d.check_start(state)
    state[0] = 1.25 if env != "halfcheetah-medium" else 0.0   # standing
    assert d.check_start(state)[0] == state[0]
