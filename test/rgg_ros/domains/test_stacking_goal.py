"""The conditional stacking objective: which pair it asks for, and where its gradient points."""
import numpy as np
import torch

from rgg_ros.diffusion.normalizers import LimitsNormalizer
from rgg_ros.domains.stacking_goal import GoalPairValue, next_goal_pair
from rgg_ros.tasks.stacking_spec import STATE_DIM, block_slice

SPREAD = [(0.6, 0, 0.03), (0, 0.6, 0.03), (-0.6, 0, 0.03), (0, -0.6, 0.03)]


def state(positions):
    s = np.zeros(STATE_DIM)
    for b, p in enumerate(positions):
        s[block_slice(b, "pos")] = p
        s[block_slice(b, "quat")] = (0, 0, 0, 1)
    return s


def value_of(plans, goals):
    norm = LimitsNormalizer(np.full(STATE_DIM, -1.0), np.full(STATE_DIM, 1.0))   # identity
    j = GoalPairValue(norm)
    j.bind_goals(goals)
    return j, torch.tensor(np.asarray(plans), dtype=torch.float32)


def test_the_next_pair_is_the_first_of_the_order_not_yet_stacked():
    j, _ = value_of([[state(SPREAD)]], [[2, 0, 1, 3]])
    built = state([SPREAD[0], SPREAD[1], SPREAD[2], (-0.6, 0, 0.09)])     # 3 already on 2
    starts = np.stack([state(SPREAD), built])
    lower, upper, done = next_goal_pair(starts, np.array([[2, 0, 1, 3], [2, 3, 0, 1]]), j.task)
    assert (lower.tolist(), upper.tolist(), done.tolist()) == ([2, 3], [0, 0], [False, False])


def test_j_is_zero_at_the_goal_and_its_gradient_moves_the_upper_block_onto_the_lower():
    start = state(SPREAD)
    end_ok = state([SPREAD[0], (0.6, 0, 0.09), SPREAD[2], SPREAD[3]])          # 1 on 0
    end_far = state(SPREAD)
    j, x = value_of([[start, end_ok], [start, end_far]], [[0, 1, 2, 3], [0, 1, 2, 3]])
    x.requires_grad_(True)
    v = j(x, torch.zeros(2, dtype=torch.long))
    assert abs(float(v[0])) < 1e-9 and float(v[1]) < -0.5
    (g,) = torch.autograd.grad(v.sum(), x)
    step = g[1, -1, block_slice(1, "pos")].numpy()
    assert step[0] > 0 and step[1] < 0      # block 1 at (0, 0.6) is pulled towards block 0 at (0.6, 0)
    assert torch.count_nonzero(g[:, 0]) == 0  # the start (inpainted) gets no gradient
