import numpy as np
import pytest

from rgg_ros.data.transition_windows import TransitionWindows, discounted_returns, episode_bounds


def toy(n_rows=12):
    # three episodes: rows 0-4 fall at 4, rows 5-8 time out at 8, rows 9-11 end with the data
    terminals = np.zeros(n_rows, bool)
    timeouts = np.zeros(n_rows, bool)
    terminals[4], timeouts[8] = True, True
    return {"observations": np.arange(n_rows * 2, dtype=np.float32).reshape(n_rows, 2),
            "actions": -np.arange(n_rows, dtype=np.float32).reshape(n_rows, 1),
            "rewards": np.ones(n_rows, np.float32), "terminals": terminals, "timeouts": timeouts}


def test_episodes_end_at_falls_time_outs_and_the_end_of_the_data():
    a = toy()
    starts, ends = episode_bounds(a["terminals"], a["timeouts"])
    assert starts.tolist() == [0, 5, 9] and ends.tolist() == [5, 9, 12]


def test_returns_are_discounted_to_the_episode_end_with_the_fall_penalised():
    a = toy()
    v = discounted_returns(a["rewards"], a["terminals"], a["timeouts"], discount=0.5, termination_penalty=-100.0)
    # the fall's own row: 1 - 100; the first row: 1 + .5 + .25 + .125 + .0625 * (1 - 100)
    assert v[4] == pytest.approx(-99.0) and v[0] == pytest.approx(1.875 + 0.0625 * -99.0)
    assert v[8] == pytest.approx(1.0) and v[5] == pytest.approx(1.875)   # a time-out is not penalised
    assert v[11] == pytest.approx(1.0)


def test_windows_stay_inside_one_episode_and_put_actions_first():
    a = toy()
    w = TransitionWindows(a, horizon=3, discount=0.5, termination_penalty=-100.0)
    # windows of 3 rows: 0-2 (3 starts) in episode 1, 2 in episode 2, 1 in episode 3
    assert w.starts.tolist() == [0, 1, 2, 5, 6, 9] and len(w) == 6
    x = w.windows(np.arange(len(w)))
    assert x.shape == (6, 3, 3)
    np.testing.assert_array_equal(x[3, :, 0], [-5, -6, -7])              # the action channel
    np.testing.assert_array_equal(x[3, :, 1:], a["observations"][5:8])   # then the observations
    full = discounted_returns(a["rewards"], a["terminals"], a["timeouts"], 0.5, -100.0)
    np.testing.assert_allclose(w.values, full[w.starts])
    with pytest.raises(ValueError, match="no episode of the dataset is 6 steps long"):
        TransitionWindows(a, horizon=6)
