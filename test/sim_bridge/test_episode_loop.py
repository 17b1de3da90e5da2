import threading
import time
from types import SimpleNamespace

from sim_bridge.episode_loop import EpisodeLoop


class Logger:
    def __init__(self):
        self.lines = []

    def info(self, text):
        self.lines.append(text)


def wait_until(condition, timeout_s=5.0):
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.01)


def test_runs_its_episodes_then_idles_and_a_reset_runs_one_more():
    stop, reset, logger = threading.Event(), threading.Event(), Logger()
    run, reported = [], []
    # Episode 1 is abandoned (None): it takes its index but is not counted or reported.
    loop = EpisodeLoop(2, lambda i: run.append(i) or (None if i == 1 else f"episode {i}"), reported.append,
                       logger, stop, reset)
    thread = threading.Thread(target=loop.run, daemon=True)
    thread.start()
    try:
        wait_until(lambda: len(reported) == 2)
        assert run == [0, 1, 2] and reported == ["episode 0", "episode 2"]
        assert logger.lines[-1] == "all 2 episode(s) done; idle until reset"
        time.sleep(0.3)
        assert run == [0, 1, 2]              # idle: no episode without a reset

        response = loop.on_reset(None, SimpleNamespace(success=False, message=""))
        assert response.success
        assert response.message == "episode 3 starts now (an unfinished episode is abandoned, not scored)"
        wait_until(lambda: len(reported) == 3)
        time.sleep(0.3)
        assert run == [0, 1, 2, 3]           # one more, then idle again
    finally:
        stop.set()
        thread.join(5.0)
    assert not thread.is_alive()


def test_waiting_for_subscribers_says_so_once_and_ends_with_stop():
    stop, logger = threading.Event(), Logger()
    loop = EpisodeLoop(1, lambda i: None, lambda r: None, logger, stop, threading.Event())
    ready = SimpleNamespace(get_subscription_count=lambda: 2)
    assert loop.wait_for_subscribers([ready], 2, "each topic")
    assert logger.lines == []

    alone = SimpleNamespace(get_subscription_count=lambda: 0)
    threading.Timer(0.3, stop.set).start()
    assert not loop.wait_for_subscribers([ready, alone], 1, "each topic")
    assert logger.lines == ["waiting for 1 subscriber(s) on each topic"]


def test_with_on_done_it_calls_it_once_after_the_last_episode_and_ends():
    stop, reset, logger = threading.Event(), threading.Event(), Logger()
    reported, done = [], []
    loop = EpisodeLoop(2, lambda i: f"episode {i}", reported.append, logger, stop, reset,
                       on_done=lambda: done.append(len(reported)))
    thread = threading.Thread(target=loop.run, daemon=True)
    thread.start()
    thread.join(5.0)
    assert not thread.is_alive() and not stop.is_set()      # ended by itself, not stopped
    assert reported == ["episode 0", "episode 1"] and done == [2]   # after the last report, once
    assert logger.lines[-1] == "all 2 episode(s) done; exiting"
