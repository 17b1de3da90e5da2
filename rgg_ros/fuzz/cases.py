"""The inputs of ``rgg bench fuzz``: seeded, bad-but-legal messages for planner_node and
sim_bridge_node, each with what a robust node must do with it (plain python: no rclpy).

Every case is a well-formed ROS message or request that a peer on the domain may send: NaN,
inf and huge numbers, positions outside the map or inside walls, frames that are wrong or
megabytes long, odd stamps, parameters of the wrong type or out of range, lifecycle transitions
a state does not have, plans without transforms or with millions of points. ``should_refuse``
says whether any OK answer to it is wrong.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from rgg_ros.domains import PlanningInputError, domain_for

HUGE = 1e30
HUGE_TEXT_CHARS = 100_000          # a frame id of this many characters
VALID_POOL = 64                    # valid positions: the starts and goals of this many of the domain's episodes
OUTSIDE_OFFSETS = (50.0, 1e3, 1e6) # beyond any map (map units) from a valid position
WALL_SEARCH_RADIUS = 3.0           # wall positions: drawn around valid ones, kept when the domain says occupied
WALL_POOL, WALL_TRIES = 16, 2000
INT32_MIN, INT32_MAX, UINT32_MAX = -2**31, 2**31 - 1, 2**32 - 1
BURST_CALLS = (4, 12)              # concurrent get_plan calls of a burst (inclusive range)

# Shares of the cases by kind; lifecycle cases are capped at every (state, transition) pair once.
WEIGHTS = {"goal_pose": 0.13, "odom": 0.07, "observation": 0.06, "get_plan": 0.14, "burst": 0.04,
           "parameter": 0.14, "lifecycle": 0.26, "plan_trajectory": 0.08, "plan": 0.08}
SIMULATOR_KINDS = ("plan_trajectory", "plan")

# Lifecycle transitions (lifecycle_msgs/Transition ids) available in each primary state; the
# shutdown ones are kept for the end, since nothing comes back from finalized.
TRANSITIONS = {"unconfigured": {1: "inactive"}, "inactive": {2: "unconfigured", 3: "active"},
               "active": {4: "inactive"}}
SHUTDOWN = {"unconfigured": 5, "inactive": 6, "active": 7}
LABELS = {1: "configure", 2: "cleanup", 3: "activate", 4: "deactivate"}
KNOWN_IDS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 10, 11, 12, 20, 21, 22, 30, 31, 32, 40, 41, 42, 50, 51, 52, 60, 61, 62)
UNKNOWN_IDS = (9, 13, 99, 200, 255)
UNKNOWN_LABELS = ("fly", "Configure", " activate", "x" * HUGE_TEXT_CHARS)
STATE_ORDER = ("active", "inactive", "unconfigured")   # lifecycle cases run in this order, then shutdown
FINALIZED_IDS = (1, 2, 3, 4, 99)


@dataclass(frozen=True)
class Case:
    index: int
    kind: str
    what: str                 # short description, for the report
    should_refuse: bool       # any OK answer is wrong
    data: dict = field(default_factory=dict)


class CaseMaker:
    """Draws cases of each kind from one seeded generator; positions come from the task's domain
    (its episodes' starts and goals, and what its checks call occupied), so any map works."""

    def __init__(self, env: str, seed: int):
        self.domain = domain_for(env)
        self.rng = np.random.default_rng(seed)
        tasks = self.domain.episode_tasks(seed, VALID_POOL, multi_task=True)
        self._valid = [tuple(float(v) for v in t.start[:2]) for t in tasks]
        self._valid += [tuple(float(v) for v in t.goal[:2]) for t in tasks if t.goal is not None]
        self._walls = self._wall_positions()
        self._index = 0
        self._stamps = 0

    def _wall_positions(self) -> list[tuple[float, float]]:
        found = []
        for _ in range(WALL_TRIES):
            x, y = np.asarray(self.valid_xy()) + self.rng.uniform(-WALL_SEARCH_RADIUS, WALL_SEARCH_RADIUS, 2)
            try:
                self.domain.check_goal((x, y))
            except PlanningInputError as e:
                if e.code.endswith("OCCUPIED"):
                    found.append((float(x), float(y)))
            if len(found) == WALL_POOL:
                break
        return found

    # ------------------------------------------------------------------ positions
    def valid_xy(self) -> tuple[float, float]:
        return self._valid[self.rng.integers(len(self._valid))]

    def bad_xy(self) -> tuple[str, tuple[float, float]]:
        """(what, position) the planner must refuse."""
        x, y = self.valid_xy()
        far = float(self.rng.choice(OUTSIDE_OFFSETS))
        options = [
            ("NaN", (math.nan, y)), ("NaN", (x, math.nan)), ("inf", (math.inf, y)), ("-inf", (x, -math.inf)),
            ("huge", (HUGE, y)), ("huge", (x, -HUGE)), ("1e300", (1e300, 1e300)),
            ("outside the map", (x + far, y)), ("outside the map", (x, y - far)),
        ]
        if self._walls:
            options.append(("inside a wall", self._walls[self.rng.integers(len(self._walls))]))
        return options[self.rng.integers(len(options))]

    def bad_frame(self, goal: bool = False) -> tuple[str, str]:
        """A frame TF cannot connect (the simulators publish map -> odom -> base_link, nothing names
        'world'); an empty frame is bad for a state, while a goal's empty frame means the planner's
        frame (``ros2 topic pub``'s default)."""
        options = [*([] if goal else [("frame ''", "")]), ("frame 'world'", "world"), ("frame 'MAP'", "MAP"), ("frame 'map '", "map "),
                   (f"frame of {HUGE_TEXT_CHARS} chars", "m" * HUGE_TEXT_CHARS), ("non-ASCII frame", "карта")]
        return options[self.rng.integers(len(options))]

    def odd_stamp(self) -> tuple[str, tuple[int, int]]:
        """An odd but legal header stamp; a counter keeps each one distinct (results, and the start of
        plans on the topic, are matched by it; a burst draws several in one case)."""
        self._stamps += 1
        i = self._stamps
        options = [("stamp 0", (0, i)), ("stamp at int32 min", (INT32_MIN, i)), ("stamp at int32 max", (INT32_MAX, i)),
                   ("nanosec beyond 1e9", (i, UINT32_MAX))]
        return options[self.rng.integers(len(options))]

    # ------------------------------------------------------------------ cases
    def _case(self, kind, what, should_refuse, **data) -> Case:
        case = Case(self._index, kind, what, should_refuse, data)
        self._index += 1
        return case

    def goal_pose(self) -> Case:
        roll = self.rng.random()
        if roll < 0.45:
            what, xy = self.bad_xy()
            return self._case("goal_pose", f"goal {what}", True, goal=xy, frame="map", stamp=None)
        if roll < 0.7:
            what, frame = self.bad_frame(goal=True)
            return self._case("goal_pose", f"goal in {what}", True, goal=self.valid_xy(), frame=frame, stamp=None)
        if roll < 0.9:
            what, stamp = self.odd_stamp()
            return self._case("goal_pose", f"goal with {what}", False, goal=self.valid_xy(), frame="map", stamp=stamp)
        return self._case("goal_pose", "valid goal", False, goal=self.valid_xy(), frame="map", stamp=None)

    def odom(self) -> Case:
        """A bad odometry message, then a valid goal: a plan from the bad state must be refused."""
        x, y = self.valid_xy()
        options = [("NaN position", (math.nan, y, 0.0, 0.0), "map"), ("inf position", (x, math.inf, 0.0, 0.0), "map"),
                   ("position 1e30", (HUGE, HUGE, 0.0, 0.0), "map"), ("velocity 1e30", (x, y, HUGE, -HUGE), "map"),
                   ("NaN velocity", (x, y, math.nan, 0.0), "map")]
        what, state, frame = options[self.rng.integers(len(options))]
        if self.rng.random() < 0.25:
            what, frame = self.bad_frame()
            state = (x, y, 0.0, 0.0)
        return self._case("odom", f"odom {what}", True, state=state, frame=frame, goal=self.valid_xy())

    def observation(self) -> Case:
        x, y = self.valid_xy()
        size = int(self.rng.choice([0, 1, 3, 5, 8, 1000, 100_000]))
        options = [("NaN", [math.nan, y, 0.0, 0.0]), ("1e30", [HUGE, y, 0.0, 0.0]), ("inf velocity", [x, y, math.inf, 0.0]),
                   (f"{size} values", [x, y, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0][:size] + [0.0] * max(0, size - 8))]
        what, values = options[self.rng.integers(len(options))]
        return self._case("observation", f"observation {what}", True, values=values, goal=self.valid_xy())

    def _call(self) -> tuple[str, bool, dict]:
        """One GetPlan request: (what, should_refuse, fields)."""
        call = dict(start=self.valid_xy(), start_frame="map", start_stamp=None, goal=self.valid_xy(),
                    goal_frame="map", goal_stamp=None)
        roll = self.rng.random()
        end = "start" if self.rng.random() < 0.5 else "goal"
        if roll < 0.4:
            what, call[end] = self.bad_xy()
            return f"{end} {what}", True, call
        if roll < 0.6:
            what, call[f"{end}_frame"] = self.bad_frame(goal=end == "goal")
            return f"{end} in {what}", True, call
        if roll < 0.85:
            what, call[f"{end}_stamp"] = self.odd_stamp()
            return f"{end} with {what}", False, call
        return "valid", False, call

    def get_plan(self) -> Case:
        what, refuse, call = self._call()
        return self._case("get_plan", f"get_plan {what}", refuse, **call)

    def burst(self) -> Case:
        n = int(self.rng.integers(BURST_CALLS[0], BURST_CALLS[1] + 1))
        calls = [self._call() for _ in range(n)]
        return self._case("burst", f"burst of {n} concurrent get_plan calls", False,
                          calls=[c for _, _, c in calls], refuse=[r for _, r, _ in calls])

    def parameter(self) -> Case:
        """(name, value, ROS type) with the answer a robust node gives; None is 'not set'."""
        options = [
            ("alpha", "1.0", "string", True), ("n_samples", "eight", "string", True), ("n_samples", 2.5, "double", True),
            ("seed", True, "bool", True), ("frame_id", 7, "integer", True), ("gap_threshold", None, "not_set", True),
            ("max_replans", [1, 2], "integer_array", True), ("on_rejection", b"\x01", "byte_array", True),
            ("n_samples", -1, "integer", True), ("n_samples", 2**62, "integer", True), ("seed", -1, "integer", True),
            ("gap_threshold", -1.0, "double", True), ("gap_threshold", math.nan, "double", True),
            ("max_state_age_s", math.inf, "double", True), ("max_replans", 99, "integer", True),
            ("on_rejection", "explode", "string", True), ("on_stale_start", "", "string", True),
            ("frame_id", "", "string", True), ("frame_id", " ", "string", True),
            ("no_such_parameter", 1, "integer", True), ("x" * 1000, 1.0, "double", True),
            ("bundle", "/etc", "string", True), ("method", "rgg", "string", True), ("alpha", 0.5, "double", True),
            ("n_steps", 4, "integer", True), ("sampler", "ddpm", "string", True),
            ("torch_threads", 2, "integer", True), ("autostart", False, "bool", True),
            ("lock_parameters", True, "bool", True),
            # Legal: must be taken (and the fuzz restores the old value after each).
            ("gap_threshold", 1, "integer", False), ("max_state_age_s", 0, "integer", False),
            ("seed", 2**63 - 1, "integer", False), ("n_samples", 0, "integer", False),
        ]
        name, value, ros_type, refuse = options[self.rng.integers(len(options))]
        shown = name if len(name) < 40 else f"{name[:8]}... ({len(name)} chars)"
        return self._case("parameter", f"set {shown} to {ros_type} {value!r}"[:100], refuse,
                          name=name, value=value, type=ros_type)

    def plan_message(self, kind: str) -> Case:
        """A plan to the simulator ('plan_trajectory' or 'plan'): every defect but 'empty' must be refused."""
        defects = ["NaN position", "inf position", "huge point count", "wrong frame", "huge frame",
                   "stamps backwards", "span of years", "empty"]
        if kind == "plan_trajectory":
            defects += ["no transforms", "no velocities", "NaN velocity"]
        defect = defects[self.rng.integers(len(defects))]
        return self._case(kind, f"{kind} {defect}", defect != "empty", defect=defect)

    @staticmethod
    def _lifecycle_pairs() -> list[tuple[str, int, str]]:
        """Every (state, transition id, label) a lifecycle case can send before the shutdown."""
        pairs = [(s, i, "") for s in STATE_ORDER for i in KNOWN_IDS + UNKNOWN_IDS if i != SHUTDOWN[s]]
        return pairs + [(s, 0, label) for s in STATE_ORDER for label in UNKNOWN_LABELS + tuple(LABELS.values())]

    LIFECYCLE_TAIL = 1 + len(FINALIZED_IDS)   # the shutdown, then the transitions a finalized node refuses

    @classmethod
    def lifecycle_capacity(cls) -> int:
        """The most lifecycle cases there are: each pair once, and the tail."""
        return len(cls._lifecycle_pairs()) + cls.LIFECYCLE_TAIL

    def lifecycle(self, count: int) -> list[Case]:
        """``count`` (state, transition) cases, at most each pair once, in STATE_ORDER; then the
        shutdown from active and a few requests to the finalized node."""
        pairs, tail = self._lifecycle_pairs(), self.LIFECYCLE_TAIL
        chosen = sorted(self.rng.choice(len(pairs), size=min(len(pairs), max(0, count - tail)), replace=False))
        picked = sorted((pairs[i] for i in chosen), key=lambda p: STATE_ORDER.index(p[0]))
        cases = []
        for state, tid, label in picked:
            valid = label in {LABELS[t] for t in TRANSITIONS[state]} if label else tid in TRANSITIONS[state]
            shown = f"label {label!r}" if len(label) < 20 else f"label of {len(label)} chars"
            cases.append(self._case("lifecycle", f"{state}: transition {shown if label else tid}", not valid,
                                    state=state, id=tid, label=label))
        cases.append(self._case("lifecycle", "active: shutdown (7)", False, state="active", id=SHUTDOWN["active"], label=""))
        cases += [self._case("lifecycle", f"finalized: transition {tid}", True, state="finalized", id=tid, label="")
                  for tid in FINALIZED_IDS]
        return cases


def make_cases(env: str, count: int, seed: int, simulator: bool = True) -> list[Case]:
    """``count`` cases of the env's family's kinds (``rgg_ros.families``: ``maze_cases``, or
    ``closed_loop_cases`` for locomotion and stacking)."""
    from rgg_ros.families import env_part

    return env_part(env, "fuzz_cases")(env, count, seed, simulator)


def maze_cases(env: str, count: int, seed: int, simulator: bool = True) -> list[Case]:
    """``count`` Maze2D cases: the other kinds shuffled, then the lifecycle ones (which end the
    node's life)."""
    maker = CaseMaker(env, seed)
    drawn, n_lifecycle = draw_kinds(maker.rng, WEIGHTS, SIMULATOR_KINDS, count, simulator, maker.lifecycle_capacity())
    cases = [maker.plan_message(kind) if kind in SIMULATOR_KINDS else getattr(maker, kind)() for kind in drawn]
    return cases + maker.lifecycle(n_lifecycle)


def draw_kinds(rng: np.random.Generator, weights: dict, simulator_kinds, count: int, simulator: bool,
               max_lifecycle: int):
    """The kinds of ``count`` cases drawn by ``weights`` (the simulator's only with ``simulator``),
    and how many lifecycle cases end the run (they end the node's life, so they come last; at most
    ``max_lifecycle``, the others drawn in their place so that there are ``count`` in all)."""
    weights = {k: w for k, w in weights.items() if simulator or k not in simulator_kinds}
    n_lifecycle = min(max_lifecycle, round(count * weights["lifecycle"] / sum(weights.values())))
    kinds = [k for k in weights if k != "lifecycle"]
    p = np.array([weights[k] for k in kinds]) / sum(weights[k] for k in kinds)
    return [kinds[k] for k in rng.choice(len(kinds), size=max(0, count - n_lifecycle), p=p)], n_lifecycle


# ---------------------------------------------------------------------- closed-loop domains
# Locomotion and block stacking: planner_node plans from every labelled state on ``observation``
# (no goal, or for kuka-stacking-conditional the goal order labelled on the state); the simulator
# holds its clock until a plan stamped with its state arrives on ``plan_joint_trajectory``.
# ``expect`` of a state: "refuse" (any plan is wrong), "plan" (it must be planned: a valid state),
# "either". ``match``: its result is found by the stamp it was sent with ("stamp"), or it has none
# the client chose (an unlabelled state, a label the node cannot read: the node stamps it "now").
CLOSED_LOOP_WEIGHTS = {"state": 0.24, "label": 0.06, "valid_state": 0.1, "stamp": 0.06, "goal": 0.08, "burst": 0.05,
                       "get_plan": 0.03, "goal_pose": 0.03, "parameter": 0.07, "lifecycle": 0.1,
                       "joint_trajectory": 0.18}
CLOSED_LOOP_SIMULATOR_KINDS = ("joint_trajectory",)
BURST_STATES = (4, 10)             # states of a burst (inclusive range)
BURST_GAPS_S = (0.0, 0.0, 0.02, 0.1)   # between a burst's states: back to back, or while one is planned
# What differs between the families (their bad states, steps, goals, plan defects): ``closed_loop_kits``.


def closed_loop_kit(domain):
    """The closed-loop fuzzer's kit of ``domain``'s family (``rgg_ros.families``: ``fuzz_kit``):
    a family without one is refused, never fuzzed as another."""
    from rgg_ros.families import FAMILIES, family_part

    try:
        kit = family_part(domain.family, "fuzz_kit")
    except ValueError:
        known = [family for family, parts in FAMILIES.items() if parts.fuzz_kit is not None]
        raise ValueError(f"the closed-loop fuzzer has no cases for the {domain.family} family "
                         f"(it knows {' and '.join(known)})") from None
    return kit(domain)


def closed_loop_family(domain) -> str:
    """The family of a closed-loop domain the fuzzer has cases for (ValueError for another)."""
    closed_loop_kit(domain)
    return domain.family


class ClosedLoopCaseMaker(CaseMaker):
    """Cases for a closed-loop domain: states (values, names, labels), stamps, goal orders, bursts,
    Maze2D-style requests it cannot serve, parameters, the lifecycle, and plans to its simulator."""

    def __init__(self, env: str, seed: int):
        self.domain = domain_for(env)
        self.rng = np.random.default_rng(seed)
        self.kit = closed_loop_kit(self.domain)
        self.conditional = env.endswith("-conditional")
        self.names = tuple(self.domain.layout.observations)
        tasks = self.domain.episode_tasks(seed, VALID_POOL, multi_task=True)
        self._states = [np.asarray(t.start, dtype=np.float64) for t in tasks]
        self._goals = [None if t.goal is None else [int(g) for g in t.goal] for t in tasks]
        self._valid = [(0.0, 0.0)]     # Maze2D-style requests (get_plan, goal_pose) need a position
        self._walls = []
        self._index = 0
        self._stamps = 0

    # ------------------------------------------------------------------ states
    def valid(self) -> tuple[list[float], list[int] | None]:
        i = int(self.rng.integers(len(self._states)))
        return self._states[i].tolist(), self._goals[i]

    def _state(self, kind, what, expect, values, names="ok", goal="ok", stamp="fresh", step=0, labels=(),
               match="stamp", **extra) -> Case:
        """``names`` / ``goal`` "ok": the domain's own (a valid goal order where the task has one)."""
        if isinstance(goal, str) and goal == "ok":
            goal = [int(g) for g in self.rng.permutation(4)] if self.conditional else None
        return self._case(kind, what, expect == "refuse", values=[float(v) for v in values],
                          names=self.names if names == "ok" else names, goal=goal, stamp=stamp, step=step,
                          labels=list(labels), expect=expect, match=match, **extra)

    def bad_values(self) -> tuple[str, list[float], tuple | None]:
        """(what, values, names) of a state the planner must refuse."""
        s, _ = self.valid()
        s = list(s)
        n = len(s)
        i = int(self.rng.integers(n))
        options = [(f"NaN {self.names[i]}", lambda v: v.__setitem__(i, math.nan)),
                   (f"inf {self.names[i]}", lambda v: v.__setitem__(i, math.inf)),
                   (f"-inf {self.names[i]}", lambda v: v.__setitem__(i, -math.inf)),
                   (f"{self.names[i]} 1e30", lambda v: v.__setitem__(i, HUGE))]
        sized = [(f"{n - 1} values", s[:-1], self.names[:-1]), (f"{n + 1} values", s + [0.0], self.names + ("extra",)),
                 ("no values", [], ()), ("7 values", s[:7], self.names[:7]),
                 ("names of another task", *self.kit.names_of_another_task(s)),
                 ("names in another order", s, tuple(reversed(self.names)))]
        options += [(w, None) for w, _, _ in sized]
        options += self.kit.bad_value_options(self.rng)
        what, edit = options[int(self.rng.integers(len(options)))]
        if edit is None:
            _, values, names = next(x for x in sized if x[0] == what)
            return what, list(values), tuple(names)
        edit(s)
        return what, s, self.names

    def state(self) -> Case:
        what, values, names = self.bad_values()
        if self.rng.random() < 0.15 and "names" not in what:   # a plain Float32MultiArray (ros2 topic pub)
            shown = "unlabelled state (no goal order)" if self.conditional else "unlabelled state"
            return self._state("state", f"{shown}: {what}", "refuse", values, names=None, stamp=None,
                               step=None, goal=None, match="any")
        return self._state("state", f"state: {what}", "refuse", values, names=names)

    def label(self) -> Case:
        """A label the node cannot read: the state has no stamp of its own, the result is stamped now."""
        values, _ = self.valid()
        options = [("stamp label 'stamp_ns=abc'", ["stamp_ns=abc"]), ("negative stamp label", ["stamp_ns=-5"]),
                   ("step label 'step=-1'", ["step=-1"]), ("step label 'step=x'", ["step=x"]),
                   ("goal label 'goal=a,b'", ["goal=a,b"]), ("goal label of 100 values", ["goal=" + ",".join(["1"] * 100)])]
        what, labels = options[int(self.rng.integers(len(options)))]
        return self._state("label", f"state with {what}", "refuse", values, stamp=None, step=None, goal=None,
                           labels=labels, match="any")

    def valid_state(self) -> Case:
        values, _ = self.valid()
        if self.rng.random() < 0.2 and not self.conditional:
            return self._state("valid_state", "valid unlabelled state", "plan", values, names=None, stamp=None,
                               step=None, goal=None, match="any")
        step = self.kit.valid_step(self.rng)
        return self._state("valid_state", "valid state", "plan", values, step=step)

    def stamp(self) -> Case:
        """A valid state with an odd stamp: it must still be planned, its outputs carry that stamp."""
        values, _ = self.valid()
        self._stamps += 1
        options = [("a stamp 60 s older than the last", "older"), ("stamp 1 ns after 1970", self._stamps),
                   ("a stamp in January 2038", 2**31 * 10**9 - 10**15 + self._stamps), ("the stamp of an earlier state", "earlier"),
                   ("step 10**12", "fresh"), ("a stamp in 2116 (past a header's int32 seconds)", 2**62 + self._stamps)]
        what, stamp = options[int(self.rng.integers(len(options)))]
        step = 10**12 if what == "step 10**12" else 0
        expect = "refuse" if "2116" in what else "plan"
        return self._state("stamp", f"valid state with {what}", expect, values, stamp=stamp, step=step)

    def goal(self) -> Case:
        values, order = self.valid()
        if not self.conditional:
            what, expect = self.kit.goal_without_goals
            return self._state("goal", what, expect, values, goal=[0, 1, 2, 3])
        options = [("no goal order", None), ("duplicates [0, 0, 1, 2]", [0, 0, 1, 2]),
                   ("out of range [0, 1, 2, 4]", [0, 1, 2, 4]), ("negative [-1, 0, 1, 2]", [-1, 0, 1, 2]),
                   ("3 blocks [0, 1, 2]", [0, 1, 2]), ("5 blocks [0, 1, 2, 3, 1]", [0, 1, 2, 3, 1]),
                   ("not whole [0.5, 1, 2, 3]", [0.5, 1, 2, 3]), ("NaN [nan, 0, 1, 2]", [math.nan, 0, 1, 2]),
                   ("valid", list(self.rng.permutation(4)))]
        what, goal = options[int(self.rng.integers(len(options)))]
        expect = "plan" if what == "valid" else "refuse"
        return self._state("goal", f"goal order {what}" if goal is not None else what, expect, values,
                           goal=[int(g) for g in goal] if what == "valid" else goal)

    def burst(self) -> Case:
        n = int(self.rng.integers(BURST_STATES[0], BURST_STATES[1] + 1))
        gap = float(self.rng.choice(BURST_GAPS_S))
        states = []
        for k in range(n):
            if k == n - 1 or self.rng.random() < 0.6:
                values, _ = self.valid()
                states.append(dict(values=values, names=self.names, expect="plan"))
            else:
                what, values, names = self.bad_values()
                states.append(dict(values=values, names=names, expect="refuse"))
        return self._case("burst", f"burst of {n} states {gap * 1e3:.0f} ms apart", False, states=states, gap_s=gap)

    def get_plan_case(self) -> Case:
        what, refuse, call = self._call()
        return self._case("get_plan", f"get_plan ({what}) to a planner without goals", True, **call)

    def goal_pose_case(self) -> Case:
        return self._case("goal_pose", "goal_pose to a planner without goals", True, goal=(1.0, 2.0), frame="map",
                          stamp=None)

    # ------------------------------------------------------------------ simulator
    def trajectory(self) -> Case:
        defects = self.kit.trajectory_defects
        names = list(defects)
        defect = names[int(self.rng.integers(len(names)))]
        return self._case("joint_trajectory", f"plan_joint_trajectory: {defect}", defects[defect], defect=defect)


def closed_loop_cases(env: str, count: int, seed: int, simulator: bool = True) -> list[Case]:
    """``count`` cases of a closed-loop domain: the others shuffled, then the lifecycle ones."""
    maker = ClosedLoopCaseMaker(env, seed)
    drawn, n_lifecycle = draw_kinds(maker.rng, CLOSED_LOOP_WEIGHTS, CLOSED_LOOP_SIMULATOR_KINDS, count, simulator,
                                    maker.lifecycle_capacity())
    make = {"get_plan": maker.get_plan_case, "goal_pose": maker.goal_pose_case, "joint_trajectory": maker.trajectory}
    cases = [(make[kind] if kind in make else getattr(maker, kind))() for kind in drawn]
    return cases + maker.lifecycle(n_lifecycle)


# What the reason of a refused closed-loop request must name (a regex), by what the case sent:
# the first entry whose key is in the case's ``what`` applies.
REASON_CLUES = (
    ("to a planner without goals", r"observation"), ("to a task without goals", r"take no goal"),
    ("no goal order", r"goal order"), ("goal order", r"goal order"),
    ("stamp label", r"stamp"), ("2116", r"header stamp"), ("step label", r"step"), ("goal label", r"goal"),
    ("values", r"values"), ("names", r"names"),
    ("rad above its limit", r"joint_\d = .* outside its limits"), ("rad below its limit", r"joint_\d = .* outside its limits"),
    ("past its limit", r"= .* rad is outside its limits"), ("inside block", r"inside each other"),
    ("sunk into the table", r"inside the table"), ("off the table", r"block\d_x=.* far outside|off the table"),
    ("quaternion", r"quaternion"), ("attached 0.5", r"attached"), ("1e4", r"root_vx.*far outside"),
    ("under the floor", r"root_z.*(far outside|inside the floor)"), ("in the floor", r"root_z.*inside the floor"),
    ("held at once", r"all held.*one block at a time"), ("m up", r"free \(not held\).*mid-air"),
)


def reason_clue(what: str) -> str | None:
    """A state with one bad value: the reason names that value (NaN / inf: also that it is)."""
    if m := re.search(r"state: (NaN|inf|-inf) (\S+)$", what):
        return rf"{re.escape(m.group(2))}.*(NaN|inf)"
    if m := re.search(r"state: (\S+) 1e30$", what):   # a block's field: the block may be named instead
        name = m.group(1)
        return re.escape(name) + (rf"|{re.escape(name.split('_')[0])}\b" if name.startswith("block") else "")
    return next((clue for key, clue in REASON_CLUES if key in what), None)
