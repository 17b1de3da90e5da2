"""Presets: named planner settings over a domain's defaults, and gap-rank's restoration settings."""
import pytest

from rgg_ros.guidance.restoration_gap import GapConfig
from rgg_ros.planner_config import PRESETS, PlannerConfig, SelectionConfig, gap_rank_config, preset_config


def test_the_fast_preset_is_gap_rank_with_fewer_restorations_and_given_settings_win():
    fast = preset_config("fast", PlannerConfig(method="rgg"))
    assert fast.method == "gap-rank" and fast.selection.restorations > 0 and fast.selection.restoration_steps > 0
    assert fast.selection.restorations < GapConfig().n_samples
    assert preset_config("", PlannerConfig()) == PlannerConfig()
    given = preset_config("fast", PlannerConfig()).with_flat(restorations=5)
    assert given.selection.restorations == 5
    with pytest.raises(ValueError, match="unknown preset 'quick'; expected one of fast"):
        preset_config("quick", PlannerConfig())
    assert set(PRESETS) == {"fast"}


def test_gap_rank_config_replaces_only_what_the_selection_sets():
    domain_reading = GapConfig(n_samples=10, n_steps=8, t_hat=0.9)
    assert gap_rank_config(domain_reading, SelectionConfig()) == domain_reading
    cfg = gap_rank_config(domain_reading, SelectionConfig(restorations=2, restoration_steps=4))
    assert (cfg.n_samples, cfg.n_steps, cfg.t_hat) == (2, 4, 0.9)
    with pytest.raises(ValueError, match="restorations must be an integer in \\[0, 64\\], got 65"):
        SelectionConfig(restorations=65)
