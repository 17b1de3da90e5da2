"""A TF buffer as tf2's: the frames' tree from ``/tf`` and ``/tf_static``, looked up at a time.

Each child frame has one parent (a transform naming another parent for it replaces the link, as
in tf2). Dynamic links keep their transforms of the last ``cache_time_s`` (by stamp, counted
from the link's newest), static links one transform valid at every time. ``lookup(target,
source, stamp_ns)`` composes the chain between any two frames of one tree, up or down, each link
interpolated between its two nearest stamps (linear translation, slerp rotation); stamp 0 asks
for the newest time every dynamic link of the chain has (tf2's "latest"). Unlike tf2, a time up
to ``tolerance_ns`` outside a link's data is taken at its nearest end instead of refused. Errors
(``TransformError``) name the frames and times. No ROS here: threads may add and look up at once.
"""
from __future__ import annotations

import bisect
import threading
from dataclasses import dataclass, field

from rgg_ros.interface.transforms import Transform

NS_PER_S = 1_000_000_000
DEFAULT_CACHE_TIME_S = 10.0     # tf2's default buffer length


class TransformError(LookupError):
    """A transform that cannot be looked up: a frame nobody published, two trees, a time
    outside the data."""


class ExtrapolationError(TransformError):
    """The time asked for lies outside a link's data by more than the tolerance."""


@dataclass(frozen=True)
class StampedTransform:
    """One geometry_msgs/TransformStamped, read as plain fields: the child's pose in the parent."""

    parent: str
    child: str
    stamp_ns: int
    transform: Transform


@dataclass(frozen=True)
class LookedUp:
    """A looked-up transform (source coordinates -> target coordinates) and the time it holds at
    (0 where every link of the chain is static, or source and target are one frame)."""

    transform: Transform
    stamp_ns: int


@dataclass
class _Link:
    parent: str
    static: bool
    stamps: list[int] = field(default_factory=list)         # sorted
    transforms: list[Transform] = field(default_factory=list)


def normalized_frame(frame: str) -> str:
    """tf2 ignores a leading slash of a frame id ('/map' is 'map')."""
    return frame[1:] if frame.startswith("/") else frame


def _seconds(ns: int) -> str:
    return f"{ns / NS_PER_S:.6f}"


class TransformBuffer:
    def __init__(self, cache_time_s: float = DEFAULT_CACHE_TIME_S):
        if not cache_time_s > 0:
            raise ValueError(f"cache_time_s {cache_time_s!r}: must be > 0")
        self.cache_ns = round(cache_time_s * NS_PER_S)
        self._links: dict[str, _Link] = {}
        self._lock = threading.Lock()
        self._added = threading.Condition(self._lock)   # wakes those waiting for a newer transform

    # ------------------------------------------------------------------ adding
    def add(self, t: StampedTransform, static: bool = False) -> None:
        """Store one transform (ValueError naming what is wrong with it: empty or equal frames,
        a negative stamp)."""
        parent, child = normalized_frame(t.parent), normalized_frame(t.child)
        if not parent or not child:
            raise ValueError(f"transform {parent!r} -> {child!r}: frame ids must be non-empty")
        if parent == child:
            raise ValueError(f"transform {parent!r} -> {child!r}: a frame cannot be its own parent")
        if t.stamp_ns < 0:
            raise ValueError(f"transform {parent!r} -> {child!r}: negative stamp {t.stamp_ns}")
        with self._lock:
            link = self._links.get(child)
            if link is None or link.parent != parent or link.static != static:
                link = self._links[child] = _Link(parent, static)   # a new parent replaces the link
            if static:
                link.stamps, link.transforms = [t.stamp_ns], [t.transform]
                self._added.notify_all()
                return
            i = bisect.bisect_left(link.stamps, t.stamp_ns)
            if i < len(link.stamps) and link.stamps[i] == t.stamp_ns:
                link.transforms[i] = t.transform          # the same time again: the newer message wins
            else:
                link.stamps.insert(i, t.stamp_ns)
                link.transforms.insert(i, t.transform)
            oldest_kept = bisect.bisect_left(link.stamps, link.stamps[-1] - self.cache_ns)
            del link.stamps[:oldest_kept], link.transforms[:oldest_kept]
            self._added.notify_all()

    def clear(self) -> None:
        with self._lock:
            self._links.clear()

    def stamps(self, child: str) -> list[int]:
        """The times the link to ``child`` from its parent holds transforms for, oldest first
        ([0] for a static link, [] for a frame with no parent)."""
        with self._lock:
            link = self._links.get(normalized_frame(child))
            return [] if link is None else [0] if link.static else list(link.stamps)

    def frames(self) -> list[str]:
        """Every frame the buffer knows (parents and children), sorted."""
        with self._lock:
            return self._known()

    # ------------------------------------------------------------------ looking up
    def lookup(self, target: str, source: str, stamp_ns: int = 0, tolerance_ns: int = 0) -> LookedUp:
        """The transform from ``source`` coordinates to ``target`` coordinates at ``stamp_ns``
        (0: the newest time the whole chain has), as tf2's lookupTransform(target, source, time)."""
        with self._lock:
            return self._lookup(normalized_frame(target), normalized_frame(source), stamp_ns, tolerance_ns)

    def wait_latest(self, target: str, source: str, min_stamp_ns: int, timeout_s: float) -> LookedUp:
        """The newest transform (as ``lookup`` at stamp 0) once it holds at ``min_stamp_ns`` or
        later, or is static; after ``timeout_s``, whatever is newest (TransformError if none)."""
        target, source = normalized_frame(target), normalized_frame(source)
        found: list[LookedUp] = []

        def fresh() -> bool:
            try:
                found[:] = [self._lookup(target, source, 0, 0)]
            except TransformError:
                return False
            return found[0].stamp_ns == 0 or found[0].stamp_ns >= min_stamp_ns

        with self._added:
            if not self._added.wait_for(fresh, timeout=timeout_s) and not found:
                return self._lookup(target, source, 0, 0)   # raises: the reason there is none
            return found[0]

    def _lookup(self, target: str, source: str, stamp_ns: int, tolerance_ns: int) -> LookedUp:
        """``lookup`` with the lock held."""
        up_source, up_target = self._path_up(source, "source"), self._path_up(target, "target")
        common = next((f for f in up_source if f in set(up_target)), None)
        if common is None:
            raise TransformError(f"could not find a connection between {target!r} and {source!r}: they are "
                                 f"not part of the same tree (known frames: {', '.join(self._known()) or 'none'})")
        chain_source = up_source[:up_source.index(common)]   # children whose links lead up to common
        chain_target = up_target[:up_target.index(common)]
        links = [(f, self._links[f]) for f in (*chain_source, *chain_target)]
        when = stamp_ns or self._latest_common(links)
        at = {f: self._at(f, link, when, tolerance_ns, target, source) for f, link in links}
        to_common_from_source = _chain(chain_source, at)
        to_common_from_target = _chain(chain_target, at)
        return LookedUp(to_common_from_target.inverse() * to_common_from_source, when)

    def _known(self) -> list[str]:
        return sorted({*self._links, *(link.parent for link in self._links.values())})

    def _path_up(self, frame: str, role: str) -> list[str]:
        """``frame`` and its ancestors up to the root."""
        if frame not in self._links and all(link.parent != frame for link in self._links.values()):
            raise TransformError(f"{role} frame {frame!r} does not exist (no transform on /tf or /tf_static names "
                                 f"it; known frames: {', '.join(self._known()) or 'none'})")
        path = [frame]
        while path[-1] in self._links:
            parent = self._links[path[-1]].parent
            if parent in path:   # a loop of parents: a faulty publisher; tf2 stops at its depth limit
                raise TransformError(f"the frames {' -> '.join(path + [parent])} form a loop")
            path.append(parent)
        return path

    @staticmethod
    def _latest_common(links: list[tuple[str, _Link]]) -> int:
        """The newest time every dynamic link has data for (0: the chain is static)."""
        newest = [link.stamps[-1] for _, link in links if not link.static]
        return min(newest) if newest else 0

    @staticmethod
    def _at(child: str, link: _Link, when: int, tolerance_ns: int, target: str, source: str) -> Transform:
        """The link parent <- child at ``when``: interpolated, or its nearest end within tolerance."""
        if link.static:
            return link.transforms[0]
        stamps = link.stamps
        if when > stamps[-1] or when < stamps[0]:
            future = when > stamps[-1]
            end = stamps[-1] if future else stamps[0]
            if abs(when - end) <= tolerance_ns:
                return link.transforms[-1 if future else 0]
            raise ExtrapolationError(
                f"lookup would require extrapolation into the {'future' if future else 'past'}: requested time "
                f"{_seconds(when)} but the {'latest' if future else 'earliest'} data is at time {_seconds(end)} "
                f"(tolerance {tolerance_ns / NS_PER_S:g} s), when looking up transform from frame [{source}] to "
                f"frame [{target}] (link {link.parent} -> {child})")
        i = bisect.bisect_left(stamps, when)
        if stamps[i] == when:
            return link.transforms[i]
        u = (when - stamps[i - 1]) / (stamps[i] - stamps[i - 1])
        return link.transforms[i - 1].interpolate(link.transforms[i], u)


def _chain(children_upward: list[str], at: dict[str, Transform]) -> Transform:
    """The transform from the first child's coordinates to the last link's parent's: the links
    composed from the top down (T_root_a * T_a_b * ... )."""
    result = Transform.identity()
    for child in reversed(children_upward):
        result = result * at[child]
    return result
