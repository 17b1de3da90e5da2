"""`rgg demo` end to end on a tiny random model, then its bag read back and reported."""
import math
from collections import Counter

from rgg_ros.bags.reader import bag_messages, read_bag
from rgg_ros.cli.main import main
from rgg_ros.interface import topics as itf

DEMO_DOMAIN = 176
EPISODES = 2
UMAZE_STEPS = 300


def test_the_recorded_bag_reads_back_with_the_expected_topics_and_counts(tiny_bundle, tmp_path, capsys):
    out = tmp_path / "demo"
    code = main(["demo", "--env", "maze2d-umaze", "--bundle", str(tiny_bundle), "--episodes", str(EPISODES),
                 "--n-steps", "2", "--domain-id", str(DEMO_DOMAIN), "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert "episode 2/2 (seed 1): score" in printed and "summary: score" in printed
    assert (out / "maze2d-umaze-demo.png").stat().st_size > 0

    bag = read_bag(out / "bag")
    assert set(bag.msgtypes) == {t.name for t in itf.RECORDED_TOPICS}
    assert bag.msgtypes["plan"] == "nav_msgs/msg/Path"
    odom_stepped = EPISODES * (UMAZE_STEPS + 1)        # the first state of each episode, then one per step
    assert {t: bag.counts[t] for t in ("plan", "plan_attribution", "goal_pose", "episode")} == {
        "plan": EPISODES, "plan_attribution": EPISODES, "goal_pose": EPISODES, "episode": EPISODES}
    # while it waits for a plan the bridge republishes its standing state every poll, so a slower
    # plan adds odometry: at least the stepped states are recorded, and not many more
    assert math.ceil(odom_stepped / itf.ODOM_RECORD_EVERY) <= bag.counts["odom"] <= \
        math.ceil(odom_stepped / itf.ODOM_RECORD_EVERY) + 10
    assert len(bag.plan_statuses) == EPISODES
    assert len([s for s in bag.statuses if s.name == itf.EPISODE_STATUS_NAME]) == EPISODES
    for episode in bag.episodes:
        (plan,) = bag.episode_plans(episode)
        assert len(plan.attribution) == len(plan.knots_xy) - 1
        assert plan.attribution_label == "unavailable (method gap-rank)"   # the default method, no gap predictor
        assert len(bag.episode_odom(episode)) > 0

    _assert_simulated_time_stamps_everything(out / "bag")

    assert main(["bag-report", str(out / "bag")]) == 0
    report = capsys.readouterr().out
    assert f"{EPISODES} plan requests: {EPISODES} planned" in report
    assert (out / "bag-report.png").stat().st_size > 0


MAZE_STEP_NS = 10_000_000          # PointMaze's simulator step, 0.01 s


def _assert_simulated_time_stamps_everything(bag_path):
    """/clock is the simulator's time: states one step apart, every header stamp and (after the
    first clock message) every bag time on it."""
    messages = list(bag_messages(bag_path, Counter(), {}))
    clocks = [m.clock.sec * 10**9 + m.clock.nanosec for t, _, m in messages if t == itf.CLOCK.name]
    assert clocks == sorted(clocks) and len(clocks) > 1
    odom = sorted({m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for t, _, m in messages if t == "odom"})
    assert set(odom) <= set(range(odom[0], odom[-1] + 1, MAZE_STEP_NS))   # on the simulator's step grid
    assert odom[0] >= clocks[0] and odom[-1] <= clocks[-1] + itf.ODOM_RECORD_EVERY * MAZE_STEP_NS
    for topic in ("plan", "goal_pose"):
        stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for t, _, m in messages if t == topic]
        assert stamps and set(stamps) <= set(odom) | set(range(odom[0], odom[-1] + 1, MAZE_STEP_NS)), topic
    first_clock = next(bag_time for t, bag_time, _ in messages if t == itf.CLOCK.name)
    later = [bag_time for t, bag_time, _ in messages if bag_time >= first_clock]
    assert max(later) <= clocks[-1] + itf.ODOM_RECORD_EVERY * MAZE_STEP_NS   # bag times are simulated, not wall
