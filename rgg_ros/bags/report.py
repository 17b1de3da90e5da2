"""The restoration-gap report of a bag: one row per plan, from the planner's recorded diagnostics."""
from __future__ import annotations

import math
import statistics
from dataclasses import dataclass

from rgg_ros.bags.reader import BagContents, RecordedStatus
from rgg_ros.interface.topics import PlanKeys


def _number(text: str | None) -> float | None:
    """A recorded value as a number; None where the node wrote 'unavailable (...)' or nothing."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class PlanRow:
    plan_id: str
    level: str
    source: str
    method: str
    predicted_gap: float | None
    gap_threshold: float | None
    flag: str                      # "true", "false" or why it is unavailable
    latency_ms: float | None
    request_latency_ms: float | None
    message: str

    @classmethod
    def from_status(cls, s: RecordedStatus) -> "PlanRow":
        v = s.values
        return cls(v.get(PlanKeys.PLAN_ID, "?"), s.level, v.get(PlanKeys.SOURCE, ""), v.get(PlanKeys.METHOD, ""),
                   _number(v.get(PlanKeys.PREDICTED_GAP)), _number(v.get(PlanKeys.GAP_THRESHOLD)),
                   v.get(PlanKeys.ARTIFACT_FLAG, "-"), _number(v.get(PlanKeys.LATENCY_MS)),
                   _number(v.get(PlanKeys.REQUEST_LATENCY_MS)), s.message)


def plan_rows(contents: BagContents) -> list[PlanRow]:
    return [PlanRow.from_status(s) for s in contents.plan_statuses]


def _fmt(value: float | None, spec: str = ".1f") -> str:
    return "-" if value is None else format(value, spec)


def format_report(contents: BagContents, rows: list[PlanRow]) -> str:
    lines = ["topics: " + ", ".join(f"{t} {n}" for t, n in sorted(contents.counts.items()))]
    header = f"{'plan':>4}  {'level':5}  {'source':9}  {'method':8}  {'predicted gap':>13}  {'b':>5}  {'flag':30}  {'latency ms':>10}  {'request ms':>10}"
    lines += [header, "-" * len(header)]
    for r in rows:
        lines.append(f"{r.plan_id:>4}  {r.level:5}  {r.source:9}  {r.method:8}  {_fmt(r.predicted_gap, '.4f'):>13}  "
                     f"{_fmt(r.gap_threshold, 'g'):>5}  {r.flag:30}  {_fmt(r.latency_ms):>10}  {_fmt(r.request_latency_ms):>10}")
        if r.level == "ERROR":
            lines.append(f"      {r.message}")
    planned = [r for r in rows if r.level != "ERROR"]
    flagged = [r for r in planned if r.flag == "true"]
    gaps = [r.predicted_gap for r in planned if r.predicted_gap is not None]
    latencies = list(r.latency_ms for r in planned if r.latency_ms is not None)
    summary = f"{len(rows)} plan requests: {len(planned)} planned, {len(rows) - len(planned)} refused (ERROR)"
    if gaps:
        summary += f"; predicted gap mean {sum(gaps) / len(gaps):.4f}, {len(flagged)} flagged above b"
    elif planned:
        summary += f"; predicted gap unavailable (method {', '.join(sorted({r.method for r in planned}))})"
    if latencies:
        summary += f"; latency median {statistics.median(latencies):.1f} ms"
    lines.append(summary)
    lines += [episode_line(e) for e in contents.episodes]
    return "\n".join(lines)


# what a closed-loop episode record holds besides its score (locomotion, stacking), in print order
CLOSED_LOOP_FIELDS = ("steps", "fell", "tower_height", "correct_pairs", "plans_applied", "held_plans", "refused_plans")


def episode_line(e: dict) -> str:
    """One episode of the bag: Maze2D's goal and wall contact, or a closed-loop episode's own fields."""
    head = f"episode {e['episode'] + 1} (seed {e['seed']}): score {e['normalized_score']:.1f}, return {e['episode_return']:.0f}"
    if "success" in e:
        return (head + f", {'goal reached' if e['success'] else 'goal not reached'}"
                f"{', wall contact at step ' + str(e['first_contact_step']) if e['wall_contact'] else ''}")
    return head + "".join(f", {k.replace('_', ' ')} {e[k]}" for k in CLOSED_LOOP_FIELDS if k in e)
