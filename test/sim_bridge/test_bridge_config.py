import pytest

from sim_bridge.bridge_config import DESCRIPTIONS, BridgeConfig, config_fields


@pytest.mark.parametrize("kw, message", [
    ({"env": "maze2d-huge"}, "unknown maze .maze2d-huge.; known: maze2d-umaze"),
    ({"rate": -1.0}, "rate must be"),
    ({"episodes": -1}, "episodes must be"),
    ({"seed": -3}, "seed must be"),
    ({"plan_timeout": 0.0}, "plan_timeout"),
    ({"frame_id": ""}, "frame_id"),
    ({"follow": "cmd_vel"}, "follow must be one of plan_trajectory, plan"),
    ({"min_subscribers": -1}, "min_subscribers"),
])
def test_bad_settings_are_refused(kw, message):
    with pytest.raises(ValueError, match=message):
        BridgeConfig(**kw)


def test_every_setting_is_described():
    assert {name for name, _ in config_fields()} == set(DESCRIPTIONS)
