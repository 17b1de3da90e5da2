"""StampSynchronizer pairs two halves of a state by stamp; PlanSchedule picks a task's plan starts."""
import pytest

from rgg_ros.interface.stamp_sync import StampSynchronizer
from rgg_ros.nodes.plan_schedule import PlanSchedule


def test_a_pair_comes_once_per_stamp_when_its_second_half_arrives_and_a_lone_half_waits():
    sync = StampSynchronizer()
    assert sync.add_first(10, "j10") is None            # waits for its block poses
    assert sync.add_second(9, "b9") is None             # another stamp: no pair
    pair = sync.add_second(10, "b10")
    assert (pair.stamp_ns, pair.first, pair.second) == (10, "j10", "b10")
    assert sync.add_first(10, "j10 again") is None      # the same state repeated: planned once
    assert sync.add_first(9, "j9") is None              # older than a pair already out


def test_within_a_tolerance_the_nearest_partner_pairs_stamped_with_the_first_stream():
    sync = StampSynchronizer(tolerance_ns=5)
    sync.add_second(100, "b100")
    sync.add_second(104, "b104")
    assert sync.add_first(110, "j110") is None             # 6 ns from the nearest: too far, waits
    pair = sync.add_first(107, "j107")
    assert (pair.stamp_ns, pair.second) == (107, "b104")
    with pytest.raises(ValueError, match="negative"):
        StampSynchronizer(tolerance_ns=-1)


def test_a_task_is_planned_at_its_start_and_once_per_executed_plan_with_the_plans_index():
    period, tolerance = 128 * 1000, 499          # 128 control steps of 1000 ns
    schedule = PlanSchedule(period, plans_per_task=3, tolerance_ns=tolerance)
    schedule.start_task(5_000)
    assert schedule.plan_index(5_000) == 0
    assert schedule.plan_index(5_000) is None                    # each plan once
    assert schedule.plan_index(5_000 + 40 * 1000) is None        # the arm executing plan 0
    assert schedule.plan_index(5_000 + period + 300) == 1        # within half a step of the plan time
    assert schedule.plan_index(5_000 + 2 * period) == 2
    assert schedule.plan_index(5_000 + 3 * period) is None       # the task has three plans
    schedule.start_task(5_000 + 3 * period + 1000)               # the next task (its goal's stamp)
    assert schedule.plan_index(5_000 + 3 * period + 1000) == 0
    fresh = PlanSchedule(period, 3, tolerance)                   # no task started: the first state does
    assert fresh.plan_index(77) == 0 and fresh.start_ns == 77
    with pytest.raises(ValueError, match="tolerance"):
        PlanSchedule(period, 3, period)
