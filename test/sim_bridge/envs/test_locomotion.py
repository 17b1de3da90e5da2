import numpy as np
import pytest

from rgg_ros.tasks.locomotion_spec import LOCOMOTION_SPECS, locomotion_spec, normalized_score
from sim_bridge.envs.locomotion import LocomotionEnv


@pytest.mark.parametrize("name,obs_dim,act_dim", [("hopper", 11, 3), ("walker2d", 17, 6), ("halfcheetah", 17, 6)])
def test_dims_are_d4rl_s(name, obs_dim, act_dim):
    env = LocomotionEnv(name)
    obs = env.reset(seed=0)
    assert obs.shape == (obs_dim,) and env.spec.action_dim == act_dim
    assert env.step(np.zeros(act_dim)).observation.shape == (obs_dim,)
    env.close()


def test_seeded_resets_and_rollouts_are_deterministic():
    def episode(seed):
        env = LocomotionEnv("hopper")
        rng = np.random.default_rng(7)
        obs = [env.reset(seed)]
        for _ in range(50):
            r = env.step(rng.uniform(-1, 1, 3))
            obs.append(r.observation)
            if r.terminated:
                break
        env.close()
        return np.array(obs)

    a, b, c = episode(3), episode(3), episode(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[0], c[0])


def test_hopper_falls_and_halfcheetah_never_terminates():
    assert locomotion_spec("hopper").terminates and not locomotion_spec("halfcheetah").terminates
    env = LocomotionEnv("hopper")
    env.reset(0)
    for t in range(1000):
        r = env.step(np.array([1.0, -1.0, 1.0]))
        if r.terminated:
            break
    assert r.terminated and t < 999
    with pytest.raises(RuntimeError, match="after the episode ended"):
        env.step(np.zeros(3))
    env.close()


def test_normalized_score_is_d4rl_s_formula():
    for name, spec in LOCOMOTION_SPECS.items():
        assert normalized_score(name, spec.random_return) == pytest.approx(0.0)
        assert normalized_score(name, spec.expert_return) == pytest.approx(100.0)
    assert normalized_score("hopper", 1000.0) == pytest.approx(100 * (1000 + 20.272305) / (3234.3 + 20.272305))
    np.testing.assert_allclose(normalized_score("walker2d", np.array([1.629008, 4592.3])), [0.0, 100.0])
    assert (locomotion_spec("halfcheetah").random_return, locomotion_spec("halfcheetah").expert_return) == \
        (-280.178953, 12135.0)


def test_bad_arguments_are_refused_by_name():
    with pytest.raises(ValueError, match="unknown locomotion env 'ant'"):
        locomotion_spec("ant")
    with pytest.raises(ValueError, match="episode_return must be finite"):
        normalized_score("hopper", float("nan"))
    env = LocomotionEnv("hopper")
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        env.reset(-1)
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(np.zeros(3))
    env.reset(0)
    with pytest.raises(ValueError, match=r"action must have shape \(3,\)"):
        env.step(np.zeros(6))
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.array([0.0, np.nan, 0.0]))
    env.close()
