import math
from dataclasses import dataclass

from rgg_ros.rejection import accepts, plan_with_rejection, replan_seed


@dataclass
class FakePlan:
    gap: float | None
    seed: int


def planner_with_gaps(gaps_by_attempt: list):
    drawn = []

    def plan_fn(seed):
        plan = FakePlan(gaps_by_attempt[len(drawn)], seed)
        drawn.append(plan)
        return plan
    return plan_fn, drawn


def test_an_accepted_first_plan_is_not_drawn_again():
    fn, drawn = planner_with_gaps([0.5])
    out = plan_with_rejection(fn, seed=7, threshold=1.0, max_replans=3)
    assert out.accepted and out.attempts == 1 and out.plan is drawn[0]


def test_replans_until_accepted_with_new_seeds():
    fn, drawn = planner_with_gaps([2.0, 1.5, 0.9, 0.1])
    out = plan_with_rejection(fn, seed=7, threshold=1.0, max_replans=3)
    assert out.accepted and out.attempts == 3 and out.plan.gap == 0.9
    assert [p.seed for p in drawn] == [7, replan_seed(7, 1), replan_seed(7, 2)] and len({p.seed for p in drawn}) == 3


def test_keeps_the_lowest_gap_when_none_is_accepted():
    fn, _ = planner_with_gaps([2.0, 1.2, 3.0])
    out = plan_with_rejection(fn, seed=0, threshold=1.0, max_replans=2)
    assert not out.accepted and out.attempts == 3 and out.plan.gap == 1.2


def test_a_nan_or_missing_gap_is_never_accepted_and_never_kept_over_a_number():
    assert not accepts(math.nan, 1.0) and not accepts(None, 1.0) and accepts(1.0, 1.0)
    fn, _ = planner_with_gaps([math.nan, 5.0])
    out = plan_with_rejection(fn, seed=0, threshold=1.0, max_replans=1)
    assert out.plan.gap == 5.0 and not out.accepted
