"""The simulator thread's run of episodes, the same for every simulator node: the configured number
of episodes (0: no limit), each reported when it finishes, then done (the node exits) or, where
the node is told to wait, idle until a reset asks for one more; the ``reset`` service and the wait
for subscribers before an episode. A node supplies how one episode runs, how a finished one is
reported and what happens when all are done."""
from __future__ import annotations

import threading
from typing import Callable, Generic, TypeVar

IDLE_POLL_S = 0.1               # how often an idle simulator thread checks for reset or shutdown

Result = TypeVar("Result")


class EpisodeLoop(Generic[Result]):
    """Runs ``run_episode(index)`` until ``stop`` is set; a None result is an abandoned episode
    (reset or shutdown): it takes its index but does not count against ``episodes``."""

    def __init__(self, episodes: int, run_episode: Callable[[int], Result | None],
                 report: Callable[[Result], None], logger, stop: threading.Event, reset: threading.Event,
                 alive: Callable[[], bool] = lambda: True, on_done: Callable[[], None] | None = None):
        """``on_done``: called once the last episode is reported, and the loop ends; None: it idles
        until a reset runs one more (the reset service keeps working)."""
        self._episodes = episodes
        self._on_done = on_done
        self._alive = alive          # False once the node's ROS context is shut down (Ctrl-C, SIGTERM)
        self._run_episode, self._report, self._logger = run_episode, report, logger
        self._stop, self._reset = stop, reset
        self.next_episode = 0                       # index of the next episode to run
        self._remaining = episodes or None          # None: no limit

    def on_reset(self, request, response):
        """The ``reset`` service (std_srvs/Trigger): abandon the current episode, start the next."""
        self._reset.set()
        response.success = True
        response.message = (f"episode {self.next_episode} starts now (an unfinished episode is abandoned, "
                            f"not scored)")
        self._logger.info(f"reset: {response.message}")
        return response

    def wait_for_subscribers(self, publishers, count: int, topics: str) -> bool:
        """Until each of ``publishers`` has ``count`` matched readers (False if stopped meanwhile):
        an episode starts only once whoever records or scores it is listening."""
        said = False
        while not self._stop.is_set():
            if all(p.get_subscription_count() >= count for p in publishers):
                return True
            if not said:
                self._logger.info(f"waiting for {count} subscriber(s) on {topics}")
                said = True
            self._stop.wait(IDLE_POLL_S)
        return False

    def run(self) -> None:
        try:
            self._run()
        except Exception:
            if not self._alive():   # the context ended under a publish (Ctrl-C): nothing left to report
                return
            raise

    def _run(self) -> None:
        while not self._stop.is_set():
            if self._reset.is_set():
                self._reset.clear()
                if self._remaining == 0:
                    self._remaining = 1      # a reset after the last episode runs one more
            if self._remaining == 0:
                self._stop.wait(IDLE_POLL_S)
                continue
            result = self._run_episode(self.next_episode)
            self.next_episode += 1
            if result is not None:
                if self._remaining is not None:
                    self._remaining -= 1
                self._report(result)
                if self._remaining == 0 and self._on_done is not None:
                    self._logger.info(f"all {self._episodes} episode(s) done; exiting")
                    self._on_done()
                    return
                if self._remaining == 0:
                    self._logger.info(f"all {self._episodes} episode(s) done; idle until reset")
