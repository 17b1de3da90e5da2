import torch

from rgg_ros.diffusion.guided_step import guided_update


class CountingGuide:
    """Objective sum(x): its gradient is one everywhere; counts the calls."""

    n_guide_steps, t_stopgrad, scale = 2, 2, 0.5

    def __init__(self):
        self.calls = 0

    def gradients(self, x, cond, t):
        self.calls += 1
        return x.sum(dim=(1, 2)), torch.ones_like(x)


def test_guidance_moves_rows_at_or_above_t_stopgrad_only():
    guide, x = CountingGuide(), torch.zeros(2, 4, 3)
    out, values = guided_update(x, {}, torch.tensor([5, 1]), guide, torch.ones(2, 1, 1), action_dim=0)
    assert guide.calls == 2 and values is not None
    assert torch.all(out[0] == 2 * guide.scale) and torch.all(out[1] == 0)


def test_a_step_where_every_row_is_below_t_stopgrad_costs_no_gradient():
    guide, x = CountingGuide(), torch.randn(3, 4, 3)
    out, values = guided_update(x, {}, torch.tensor([1, 0, 1]), guide, torch.ones(3, 1, 1), action_dim=0)
    assert guide.calls == 0 and values is None
    assert torch.equal(out, x)
