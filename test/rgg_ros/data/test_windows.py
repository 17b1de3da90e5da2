import numpy as np
import pytest

from rgg_ros.data.windows import WindowSampler, goal_segments


def _toy():
    # 3 segments: arrival at row 9 (goal A -> B), timeout at row 19, then goal C to the end
    n = 30
    obs = np.zeros((n, 4), np.float32)
    obs[:, 0] = np.arange(n)
    obs[:, 2] = 1.0  # moving
    goals = np.zeros((n, 2), np.float32)
    goals[10:] = 1.0
    goals[20:] = 2.0
    timeouts = np.zeros(n, bool)
    timeouts[19] = True
    timeouts[-1] = True
    return obs, goals, timeouts


def test_segments_cut_at_goal_changes_and_timeouts():
    _, goals, timeouts = _toy()
    seg = goal_segments(goals, timeouts)
    assert seg.starts.tolist() == [0, 10, 20]
    assert seg.ends.tolist() == [10, 20, 30]
    assert seg.arrived.tolist() == [True, False, False]


def test_windows_are_strided_and_padded_only_after_arrival():
    obs, goals, timeouts = _toy()
    s = WindowSampler(obs, goals, timeouts, knots=4, stride=3)
    # arrived segment: starts 0..6 (>= 2 real knots); timeout segments: windows must fit (span 9)
    assert set(s.starts.tolist()) == set(range(0, 7)) | {10} | {20}
    w = s.windows(np.flatnonzero(s.starts == 5))[0]
    assert w[:, 0].tolist() == [5, 8, 9, 9]          # rows 5, 8, then the arrival row 9 twice
    assert w[:, 2].tolist() == [1, 1, 0, 0]          # padded knots are at rest
    full = s.windows(np.flatnonzero(s.starts == 10))[0]
    assert full[:, 0].tolist() == [10, 13, 16, 19] and np.all(full[:, 2] == 1)


def test_sampler_refuses_windows_that_cannot_fit():
    obs, goals, timeouts = _toy()
    goals[:] = 0
    goals[5:] = 1
    timeouts[:] = True
    with pytest.raises(ValueError, match="no window"):
        WindowSampler(obs, goals, timeouts, knots=8, stride=4)
