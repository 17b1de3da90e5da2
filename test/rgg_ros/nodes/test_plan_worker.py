import threading

from rgg_ros.nodes.latest_state import LatestState, StampedState
from rgg_ros.nodes.plan_worker import LatestWinsWorker

WAIT_S = 5.0


def blocking_worker(seen, gate, slots=("service", "goal"), **kw):
    """A worker whose handler records payloads but finishes only once ``gate`` is set;
    ``worker.started`` is set when the first job is running."""
    started = threading.Event()

    def handler(payload):
        started.set()
        gate.wait(WAIT_S)
        seen.append(payload)
        return payload * 10
    worker = LatestWinsWorker(handler, slots, **kw)
    worker.started = started
    worker.start()
    return worker


def test_a_newer_job_supersedes_the_pending_one_and_nothing_queues():
    seen, gate, superseded = [], threading.Event(), []
    worker = blocking_worker(seen, gate, on_superseded=superseded.append)
    try:
        running = worker.submit("goal", 1)          # taken by the thread, blocks on the gate
        assert worker.started.wait(WAIT_S)
        pending = [worker.submit("goal", i) for i in (2, 3, 4)]
        gate.set()
        assert running.wait(WAIT_S) and pending[-1].wait(WAIT_S)
        assert seen == [1, 4] and pending[-1].result == 40
        assert [j.payload for j in superseded] == [2, 3] and all(j.superseded and j.done for j in pending[:2])
    finally:
        worker.stop()


def test_service_slot_goes_before_goals_and_cancel_drops_a_pending_job():
    seen, gate = [], threading.Event()
    worker = blocking_worker(seen, gate)
    try:
        first = worker.submit("goal", 1)
        assert worker.started.wait(WAIT_S)
        goal, service = worker.submit("goal", 2), worker.submit("service", 3)
        assert worker.cancel(goal) and goal.cancelled and goal.done
        dropped = worker.submit("goal", 5)
        gate.set()
        assert first.wait(WAIT_S) and service.wait(WAIT_S) and dropped.wait(WAIT_S)
        assert seen == [1, 3, 5]
    finally:
        worker.stop()


def test_a_failing_job_is_reported_and_the_worker_keeps_going():
    errors = []

    def handler(payload):
        if payload == "bad":
            raise RuntimeError("boom")
        return payload

    worker = LatestWinsWorker(handler, ("goal",), on_error=lambda job, e: errors.append(str(e)))
    worker.start()
    try:
        bad = worker.submit("goal", "bad")
        assert bad.wait(WAIT_S) and isinstance(bad.error, RuntimeError) and errors == ["boom"]
        good = worker.submit("goal", "good")
        assert good.wait(WAIT_S) and good.result == "good"
    finally:
        assert worker.stop()


def test_the_after_hook_runs_once_the_caller_has_its_result():
    order = []
    done_when_after_ran = []

    def after(job):
        done_when_after_ran.append(job.done)
        order.append(("after", job.result))

    worker = LatestWinsWorker(lambda p: order.append(("handler", p)) or p + 1, ("goal",), after=after)
    worker.start()
    try:
        job = worker.submit("goal", 1)
        assert job.wait(WAIT_S) and job.result == 2
    finally:
        assert worker.stop()
    assert order == [("handler", 1), ("after", 2)] and done_when_after_ran == [True]


def test_a_job_answered_and_in_its_after_hook_is_no_longer_planning():
    in_after, release = threading.Event(), threading.Event()

    def after(_job):
        in_after.set()
        release.wait(WAIT_S)

    worker = LatestWinsWorker(lambda p: p, ("goal",), after=after)
    worker.start()
    try:
        job = worker.submit("goal", 1)
        assert in_after.wait(WAIT_S) and job.done
        assert not worker.planning("goal") and worker.busy   # publishing still holds the thread
        release.set()
    finally:
        assert worker.stop()


def test_stop_cancels_pending_jobs_and_refuses_new_ones():
    seen, gate = [], threading.Event()
    worker = blocking_worker(seen, gate)
    running = worker.submit("goal", 1)
    assert worker.started.wait(WAIT_S)
    pending = worker.submit("goal", 2)
    gate.set()
    assert worker.stop()
    assert running.done and pending.done and pending.cancelled and seen == [1]
    late = worker.submit("goal", 3)
    assert late.cancelled and late.done


def test_latest_state_waits_for_one_at_least_as_new_as_asked():
    states = LatestState()
    assert states.wait_newer(0, 0.01) is None
    states.update(StampedState([0, 0, 0, 0], "map", 10, "odom"))
    assert states.wait_newer(20, 0.01).stamp_ns == 10           # timed out: the newest will do
    threading.Timer(0.05, states.update, [StampedState([1, 0, 0, 0], "map", 20, "odom")]).start()
    assert states.wait_newer(20, WAIT_S).stamp_ns == 20


def test_stop_cancels_the_running_plan_at_its_next_step_and_answers_every_job_once():
    import time

    from rgg_ros.diffusion.cancellation import raise_if_cancelled

    started, cancelled = threading.Event(), []

    def long_plan(payload):        # a plan of many denoising steps, each checking for cancellation
        started.set()
        for _ in range(1000):
            raise_if_cancelled()
            time.sleep(0.01)
        return payload

    worker = LatestWinsWorker(long_plan, ("service", "goal"), on_cancelled=lambda job: cancelled.append(job.payload))
    worker.start()
    running = worker.submit("goal", 1)
    assert started.wait(WAIT_S)
    pending = worker.submit("service", 2)
    t0 = time.monotonic()
    assert worker.stop()
    assert time.monotonic() - t0 < 1.0                    # one step, not the 10 s plan
    assert running.cancelled and pending.cancelled and running.result is None and running.error is None
    late = worker.submit("goal", 3)
    assert late.cancelled and sorted(cancelled) == [1, 2, 3]


def test_a_plan_outside_a_cancellable_block_never_sees_a_token():
    from rgg_ros.diffusion.cancellation import PlanningCancelled, cancellable, raise_if_cancelled

    raise_if_cancelled()   # no token: nothing to cancel
    event = threading.Event()
    with cancellable(event):
        raise_if_cancelled()
        event.set()
        try:
            raise_if_cancelled()
        except PlanningCancelled:
            pass
        else:
            raise AssertionError("a set token did not cancel")
    raise_if_cancelled()   # the block's token is gone with it
