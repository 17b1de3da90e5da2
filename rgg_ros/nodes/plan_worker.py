"""One planning thread fed through single-job slots: the newest job in a slot wins.

Message callbacks only drop a job into a slot and return, so services and topics stay
responsive while a plan is computed. Each slot holds at most one pending job; a newer one
supersedes it (the superseded job is finished as such, never run), so nothing queues without
bound. Slots are served in priority order (a waiting service caller before a topic goal).
An optional ``after`` hook runs on the same thread once a job is finished, so a caller waiting
for the result is answered before slower follow-up work (publishing it on topics) is done.

``stop()`` cancels every pending job and the running one: the running plan stops at its next
denoising step (``rgg_ros.diffusion.cancellation``), so stopping takes one step, not a whole
plan. ``cancel(job)`` does the same for one job (an action client's cancel request). Each
cancelled job is handed to ``on_cancelled`` once, so its requester can be answered.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any, Callable

from rgg_ros.diffusion.cancellation import PlanningCancelled, cancellable

THREAD_JOIN_TIMEOUT_S = 5.0   # how long stop() waits for a plan in progress to reach its next step


@dataclass
class Job:
    slot: str
    payload: Any
    result: Any = None
    error: Exception | None = None
    superseded: bool = False
    cancelled: bool = False
    _done: threading.Event = field(default_factory=threading.Event, repr=False)
    # set to stop this job's plan at its next denoising step (stop() sets the running job's)
    _cancel: threading.Event = field(default_factory=threading.Event, repr=False)

    def wait(self, timeout_s: float | None = None) -> bool:
        """True once the job was run, superseded or cancelled."""
        return self._done.wait(timeout_s)

    @property
    def done(self) -> bool:
        return self._done.is_set()

    def finish(self) -> None:
        self._done.set()


class LatestWinsWorker:
    """Runs ``handler(job.payload)`` on one thread; ``slots`` lists slot names, highest priority first."""

    def __init__(self, handler: Callable[[Any], Any], slots: tuple[str, ...],
                 on_superseded: Callable[[Job], None] | None = None,
                 on_error: Callable[[Job, Exception], None] | None = None,
                 after: Callable[[Job], None] | None = None, name: str = "planner",
                 on_cancelled: Callable[[Job], None] | None = None):
        self._handler = handler
        self._on_cancelled = on_cancelled
        self._after = after
        self._slots = tuple(slots)
        self._pending: dict[str, Job | None] = {s: None for s in self._slots}
        self._on_superseded = on_superseded
        self._on_error = on_error
        self._wake = threading.Condition()
        self._stopping = False
        self._running: Job | None = None
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def submit(self, slot: str, payload: Any) -> Job:
        if slot not in self._pending:
            raise KeyError(f"unknown slot {slot!r}; slots are {self._slots}")
        job = Job(slot, payload)
        with self._wake:
            stopping = self._stopping
            if not stopping:
                old, self._pending[slot] = self._pending[slot], job
                self._wake.notify()
        if stopping:            # raced with stop(): answered as cancelled, like the pending ones
            self._cancelled(job)
            return job
        if old is not None:
            old.superseded = True
            old.finish()
            if self._on_superseded:
                self._on_superseded(old)
        return job

    def cancel(self, job: Job) -> bool:
        """Drop a job that has not started (a caller that stopped waiting); True if it was dropped."""
        with self._wake:
            if self._pending.get(job.slot) is job:
                self._pending[job.slot] = None
                job.cancelled = True
                job.finish()
                return True
        return False

    def cancel_running(self, job: Job) -> bool:
        """Stop ``job`` if it is being planned, at its next denoising step (it then goes to
        ``on_cancelled``); True if it was running."""
        with self._wake:
            if self._running is job:
                job._cancel.set()
                return True
        return False

    @property
    def busy(self) -> bool:
        with self._wake:
            return self._running is not None or any(self._pending.values())

    def planning(self, slot: str) -> bool:
        """Whether a job of ``slot`` is being planned now (not one answered and still in ``after``)."""
        with self._wake:
            job = self._running
            return job is not None and not job.done and job.slot == slot

    def waiting(self, slot: str) -> bool:
        """Whether a job of ``slot`` waits for the planning thread."""
        with self._wake:
            return self._pending.get(slot) is not None

    def stop(self, timeout_s: float = THREAD_JOIN_TIMEOUT_S) -> bool:
        """Cancel pending jobs and the running one (at its next denoising step); True if the
        thread ended in time."""
        with self._wake:
            self._stopping = True
            pending = [j for j in self._pending.values() if j is not None]
            self._pending = {s: None for s in self._slots}
            if self._running is not None:
                self._running._cancel.set()
            self._wake.notify_all()
        for job in pending:
            self._cancelled(job)
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        return not self._thread.is_alive()

    def _cancelled(self, job: Job) -> None:
        job.cancelled = True
        job.finish()
        if self._on_cancelled:
            try:
                self._on_cancelled(job)
            except Exception as e:   # answering one requester must not keep the others waiting
                if self._on_error:
                    self._on_error(job, e)

    def _next_job(self) -> Job | None:
        with self._wake:
            self._wake.wait_for(lambda: self._stopping or any(self._pending.values()))
            if self._stopping:
                return None
            slot = next(s for s in self._slots if self._pending[s] is not None)
            job, self._pending[slot] = self._pending[slot], None
            self._running = job
            return job

    def _loop(self) -> None:
        while (job := self._next_job()) is not None:
            try:
                with cancellable(job._cancel):
                    job.result = self._handler(job.payload)
            except PlanningCancelled:
                self._cancelled(job)
                with self._wake:
                    self._running = None
                continue
            except Exception as e:  # the worker must survive any bad job
                job.error = e
            job.finish()
            if job.error is None and self._after is not None:
                try:
                    self._after(job)
                except Exception as e:
                    job.error = e
            if job.error is not None and self._on_error:
                self._on_error(job, job.error)
            with self._wake:
                self._running = None
