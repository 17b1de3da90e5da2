"""What the demos share: the mean score line."""
from rgg_ros.cli.demo_common import say_mean_score


def test_several_episodes_get_a_mean_and_standard_error(capsys):
    say_mean_score([{"normalized_score": s} for s in (20.0, 22.0, 24.0, 26.0)])
    # sample standard deviation 2.582 over sqrt(4)
    assert capsys.readouterr().out.strip() == "normalized score over 4 episodes: 23.0 +- 1.3"


def test_one_episode_has_no_mean_line(capsys):
    say_mean_score([{"normalized_score": 20.0}])
    assert capsys.readouterr().out == ""
