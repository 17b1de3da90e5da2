"""What ``rgg bench soak`` found: requests answered and failed, the planner_node's resident memory
over the soak, latencies; and its printed form with the PASS / FAIL verdict."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

RSS_GROWTH_BOUND_MB = 50.0     # after the warm-up: a leak of 25 kB per plan over 2,000 plans goes past it
PROBLEMS_KEPT = 20             # failures listed in the report (all are counted)
PERCENTILES = (50, 99)


@dataclass
class SoakReport:
    plans: int                                   # requests meant to be sent
    request_kind: str
    sent: int = 0
    answered: int = 0                            # requests with at least one result
    failures: list[str] = field(default_factory=list)     # the first PROBLEMS_KEPT, of every kind below
    refused: int = 0                             # valid requests answered with a code other than NONE
    unanswered: int = 0                          # no result within REQUEST_TIMEOUT_S
    duplicated: int = 0                          # more than one result
    wrong_plans: int = 0                         # a plan missing, not finite, elsewhere than its start, out of bounds
    crash: str | None = None                     # how the node ended, when it did
    rss_mb: list[tuple[int, float]] = field(default_factory=list)    # (plans done, VmRSS)
    warmup: int = 0
    round_trip_ms: list[float] = field(default_factory=list)         # sent -> result, after the warm-up
    planner_ms: list[float] = field(default_factory=list)            # the planner's own time (its result)
    rss_growth_bound_mb: float = RSS_GROWTH_BOUND_MB
    seconds: float = 0.0

    @property
    def failed(self) -> int:
        return self.refused + self.unanswered + self.duplicated + self.wrong_plans + (self.plans - self.sent)

    @property
    def rss_after_warmup_mb(self) -> float | None:
        return self.rss_mb[0][1] if self.rss_mb else None

    @property
    def rss_end_mb(self) -> float | None:
        return self.rss_mb[-1][1] if self.rss_mb else None

    @property
    def rss_growth_mb(self) -> float | None:
        return None if len(self.rss_mb) < 2 else self.rss_end_mb - self.rss_after_warmup_mb

    @property
    def rss_ok(self) -> bool:
        return self.rss_growth_mb is not None and self.rss_growth_mb <= self.rss_growth_bound_mb

    @property
    def ok(self) -> bool:
        return self.crash is None and self.failed == 0 and self.answered == self.plans and self.rss_ok

    def note(self, text: str) -> None:
        if len(self.failures) < PROBLEMS_KEPT:
            self.failures.append(text)


def _percentiles(values: list[float]) -> str:
    if not values:
        return "none measured"
    p = np.percentile(values, PERCENTILES)
    return ", ".join(f"p{q} {v:.1f}" for q, v in zip(PERCENTILES, p)) + f" ms (max {max(values):.1f})"


def format_soak_report(r: SoakReport) -> str:
    rss = ", ".join(f"{done}: {mb:.0f}" for done, mb in r.rss_mb) or "not sampled"
    growth = "unknown (fewer than 2 samples)" if r.rss_growth_mb is None else f"{r.rss_growth_mb:+.1f} MB"
    lines = [
        f"plans: {r.plans} requested ({r.request_kind}), {r.sent} sent, {r.answered} answered, in {r.seconds:.0f} s",
        f"failures: {r.failed} (refused {r.refused}, unanswered {r.unanswered}, more than one result {r.duplicated}, "
        f"wrong plans {r.wrong_plans}, not sent {r.plans - r.sent}); crash: {r.crash or 'none'}",
        *[f"  {f}" for f in r.failures],
        f"planner_node RSS (plans done: MB): {rss}",
        f"RSS after the warm-up ({r.warmup} plans) -> end: "
        + ("n/a" if r.rss_end_mb is None else f"{r.rss_after_warmup_mb:.0f} -> {r.rss_end_mb:.0f} MB")
        + f"; growth {growth} (bound {r.rss_growth_bound_mb:g} MB): {'PASS' if r.rss_ok else 'FAIL'}",
        f"latency after the warm-up, request sent -> result received: {_percentiles(r.round_trip_ms)}",
        f"the planner's own time per plan: {_percentiles(r.planner_ms)}",
        "PASS" if r.ok else "FAIL",
    ]
    return "\n".join(lines)
