"""Maze geometry the controllers and evaluators share: cells, world coordinates, wall tests.

World frame (gymnasium-robotics PointMaze, ``maze_size_scaling = 1``): the map centre is the origin,
x grows with the column, y shrinks with the row. Cell (r, c) has its centre at
``x = (c + 0.5) * s - cols * s / 2`` and ``y = rows * s / 2 - (r + 0.5) * s``; every wall cell is a
solid box of the cell's size. The ball is a sphere of radius 0.1.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from rgg_ros.tasks.maze_maps import MazeSpec, get_maze_spec

BALL_RADIUS = 0.1
# A point moved out of a wall is put this far beyond the margin, so that rounding of its
# coordinates cannot put it back inside (1 micrometre: far below any controller's precision).
FREE_CLEARANCE = 1e-6
# Four-connected moves between open cells: the expert never cuts a wall corner diagonally.
_NEIGHBOURS = ((-1, 0), (1, 0), (0, -1), (0, 1))


class MazeGeometry:
    """Cell <-> world conversion, wall tests and grid shortest paths for one maze layout."""

    def __init__(self, spec: MazeSpec | str, cell_size: float = 1.0, ball_radius: float = BALL_RADIUS):
        self.spec = get_maze_spec(spec) if isinstance(spec, str) else spec
        self.grid = self.spec.grid
        self.rows, self.cols = self.grid.shape
        self.cell_size = float(cell_size)
        self.ball_radius = float(ball_radius)
        self.x_center = self.cols * self.cell_size / 2.0
        self.y_center = self.rows * self.cell_size / 2.0

    # ----------------------------------------------------------------- cells and coordinates
    @cached_property
    def open_cells(self) -> np.ndarray:
        """(n, 2) int array of (row, col) of every open cell, row-major order."""
        return np.argwhere(self.grid == 0)

    @cached_property
    def wall_cells(self) -> np.ndarray:
        return np.argwhere(self.grid == 1)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the whole map, outer walls included."""
        return (-self.x_center, self.x_center, -self.y_center, self.y_center)

    def cell_to_world(self, rowcol) -> np.ndarray:
        """Centre of cell(s) (..., 2) [row, col] in world (..., 2) [x, y]."""
        rc = np.asarray(rowcol, dtype=np.float64)
        x = (rc[..., 1] + 0.5) * self.cell_size - self.x_center
        y = self.y_center - (rc[..., 0] + 0.5) * self.cell_size
        return np.stack([x, y], axis=-1)

    def world_to_cell(self, xy) -> np.ndarray:
        """Cell(s) (..., 2) [row, col] containing world point(s) (..., 2); may lie outside the map."""
        p = np.asarray(xy, dtype=np.float64)
        row = np.floor((self.y_center - p[..., 1]) / self.cell_size)
        col = np.floor((p[..., 0] + self.x_center) / self.cell_size)
        return np.stack([row, col], axis=-1).astype(np.int64)

    def is_open_cell(self, rowcol) -> bool:
        r, c = int(rowcol[0]), int(rowcol[1])
        return 0 <= r < self.rows and 0 <= c < self.cols and self.grid[r, c] == 0

    def in_map(self, xy) -> np.ndarray:
        p = np.asarray(xy, dtype=np.float64)
        xmin, xmax, ymin, ymax = self.bounds
        return (p[..., 0] > xmin) & (p[..., 0] < xmax) & (p[..., 1] > ymin) & (p[..., 1] < ymax)

    # ----------------------------------------------------------------- wall tests
    def _wall_at(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Wall lookup that treats everything outside the map as wall."""
        inside = (rows >= 0) & (rows < self.rows) & (cols >= 0) & (cols < self.cols)
        wall = np.ones(rows.shape, dtype=bool)
        wall[inside] = self.grid[rows[inside], cols[inside]] == 1
        return wall

    def in_wall(self, xy, radius: float | None = None) -> np.ndarray:
        """True where a ball of ``radius`` (default: the ball's) centred at xy overlaps a wall.

        Works on any (..., 2) array. A point outside the map counts as inside a wall. With
        radius 0 a point exactly on a wall face is not inside it.
        """
        r = self.ball_radius if radius is None else float(radius)
        if r > 0.5 * self.cell_size:
            raise ValueError(f"radius {r} larger than half a cell is not supported")
        p = np.asarray(xy, dtype=np.float64)
        cells = self.world_to_cell(p)
        hit = ~self.in_map(p)
        half = 0.5 * self.cell_size
        # Any wall within r <= half a cell lies in the 3x3 block of cells around the point.
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = cells[..., 0] + dr, cells[..., 1] + dc
                wall = self._wall_at(rr, cc)
                centre = self.cell_to_world(np.stack([rr, cc], axis=-1))
                hit |= wall & (_signed_box_distance(p, centre, half) < r)
        return hit

    def plan_crossings(self, states, radius: float = 0.0) -> np.ndarray:
        """``segment_hits_wall`` for every transition of plans (..., K, >=2): (..., K-1) bools."""
        states = np.asarray(states)
        return self.segment_hits_wall(states[..., :-1, :2], states[..., 1:, :2], radius)

    def segment_hits_wall(self, p, q, radius: float = 0.0) -> np.ndarray:
        """True where the straight move p -> q passes within ``radius`` of a wall (default: crosses one).

        ``p`` and ``q`` are (..., 2) world points. radius 0 asks whether the segment enters a wall
        box; the ball's radius asks whether the ball itself would touch one. Endpoints outside the
        map count as hits.
        """
        p = np.asarray(p, dtype=np.float64)
        q = np.asarray(q, dtype=np.float64)
        shape = np.broadcast_shapes(p.shape, q.shape)[:-1]
        p = np.broadcast_to(p, shape + (2,)).reshape(-1, 2)
        q = np.broadcast_to(q, shape + (2,)).reshape(-1, 2)
        hit = ~self.in_map(p) | ~self.in_map(q)
        half = 0.5 * self.cell_size
        centres = self.cell_to_world(self.wall_cells)  # (W, 2)
        chunk = 8192
        for s in range(0, len(p), chunk):
            ps, qs = p[s:s + chunk, None, :], q[s:s + chunk, None, :]
            lo, hi = np.minimum(ps, qs), np.maximum(ps, qs)
            # Only boxes whose inflated extent overlaps the segment's bounding box can be hit.
            near = np.all((lo <= centres + half + radius) & (hi >= centres - half - radius), axis=-1)
            if not near.any():
                continue
            idx_seg, idx_box = np.nonzero(near)
            d, enters = _segment_box_distance(ps[idx_seg, 0], qs[idx_seg, 0], centres[idx_box], half)
            crosses = enters | (d < radius)
            hit_chunk = np.zeros(len(ps), dtype=bool)
            np.logical_or.at(hit_chunk, idx_seg, crosses)
            hit[s:s + chunk] |= hit_chunk
        return hit.reshape(shape)

    # ----------------------------------------------------------------- free space
    def is_free(self, xy, margin: float = 0.0) -> bool:
        """The point lies inside the map and at least ``margin`` from every wall (on the margin is free)."""
        p = np.asarray(xy, dtype=np.float64).reshape(2)
        return bool(self.in_map(p)) and not bool(self.in_wall(p, radius=margin))

    def nearest_free_point(self, xy, margin: float = 0.0) -> "NearestFree":
        """The point of free space (``is_free`` with ``margin``) nearest to ``xy``, and how far it is.

        A free point is its own nearest (distance 0). Otherwise the answer is exact: free space is
        the union over open cells of the cell's square, shrunk by ``margin`` on each side that
        borders a wall, less a disk of radius ``margin`` around each corner whose diagonal
        neighbour alone is a wall; the nearest point of each such piece is one of a few candidates
        (see ``_cell_candidates``). A moved point lies ``FREE_CLEARANCE`` beyond the margin.
        """
        p = np.asarray(xy, dtype=np.float64).reshape(2)
        m = float(margin)
        if not 0.0 <= m <= 0.5 * self.cell_size - FREE_CLEARANCE:
            raise ValueError(f"margin {m} must be in [0, half a cell) (cell size {self.cell_size})")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"point {p.tolist()} is not finite")
        if self.is_free(p, m):
            return NearestFree(p.copy(), 0.0)
        best, best_d = None, np.inf
        for row, col in self.open_cells:
            for q in self._cell_candidates(p, int(row), int(col), m + FREE_CLEARANCE):
                d = float(np.linalg.norm(q - p))
                if d < best_d:
                    best, best_d = q, d
        if best is None or not self.is_free(best, m):
            raise ValueError(f"{self.spec.name} has no free point at margin {m}")
        return NearestFree(best, best_d)

    def _cell_candidates(self, p: np.ndarray, row: int, col: int, m: float) -> list[np.ndarray]:
        """Points of open cell (row, col)'s free piece among which the one nearest to ``p`` is.

        The piece is a box less corner disks. A distance's minimum over it lies at ``p``'s
        projection onto the box (when outside every disk), or on its boundary: on a straight edge
        (the foot of the perpendicular, or an end of the edge: a box corner or where a disk cuts
        it) or on a disk's arc (the radial projection, or an end of the arc).
        """
        half = 0.5 * self.cell_size
        cx, cy = self.cell_to_world((row, col))

        def wall(dr: int, dc: int) -> bool:   # rows grow downwards: row - 1 is the +y neighbour
            return bool(self._wall_at(np.array([row + dr]), np.array([col + dc]))[0])

        lo = np.array([cx - half + (m if wall(0, -1) else 0.0), cy - half + (m if wall(1, 0) else 0.0)])
        hi = np.array([cx + half - (m if wall(0, 1) else 0.0), cy + half - (m if wall(-1, 0) else 0.0)])
        disks = [(np.array([cx + sx * half, cy + sy * half]), sx, sy)
                 for sx in (-1, 1) for sy in (-1, 1)
                 if m > 0 and wall(-sy, sx) and not wall(0, sx) and not wall(-sy, 0)]
        box_corners = [np.array([x, y]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])]
        feet = [np.array([np.clip(p[0], lo[0], hi[0]), y]) for y in (lo[1], hi[1])] + \
               [np.array([x, np.clip(p[1], lo[1], hi[1])]) for x in (lo[0], hi[0])]
        candidates = [np.clip(p, lo, hi), *box_corners, *feet]
        for k, sx, sy in disks:
            candidates += [k + np.array([-sx * m, 0.0]), k + np.array([0.0, -sy * m])]
            r = float(np.linalg.norm(p - k))
            if r > 0:
                candidates.append(k + m * (p - k) / r)
        tol = 1e-12   # a candidate built on a boundary may miss it by a rounding
        return [q for q in candidates
                if np.all(q >= lo - tol) and np.all(q <= hi + tol)
                and all(np.linalg.norm(q - k) >= m - tol for k, _, _ in disks)]

    # ----------------------------------------------------------------- grid paths
    @cached_property
    def _distance_fields(self) -> dict[tuple[int, int], np.ndarray]:
        return {}

    def distance_field(self, goal_cell) -> np.ndarray:
        """BFS distance (in moves) from every cell to ``goal_cell``; -1 for walls and unreachable."""
        key = (int(goal_cell[0]), int(goal_cell[1]))
        if key not in self._distance_fields:
            if not self.is_open_cell(key):
                raise ValueError(f"goal cell {key} is not an open cell of {self.spec.name}")
            dist = np.full(self.grid.shape, -1, dtype=np.int64)
            dist[key] = 0
            queue = deque([key])
            while queue:
                r, c = queue.popleft()
                for dr, dc in _NEIGHBOURS:
                    nr, nc = r + dr, c + dc
                    if self.is_open_cell((nr, nc)) and dist[nr, nc] < 0:
                        dist[nr, nc] = dist[r, c] + 1
                        queue.append((nr, nc))
            self._distance_fields[key] = dist
        return self._distance_fields[key]

    def next_cell(self, cell, goal_cell) -> tuple[int, int]:
        """The neighbour of ``cell`` one move closer to ``goal_cell`` (the cell itself at the goal)."""
        dist = self.distance_field(goal_cell)
        cur = (int(cell[0]), int(cell[1]))
        if not self.is_open_cell(cur) or dist[cur] < 0:
            raise ValueError(f"cell {cur} is not an open cell connected to {tuple(goal_cell)}")
        if dist[cur] == 0:
            return cur
        r, c = cur
        return min(
            ((r + dr, c + dc) for dr, dc in _NEIGHBOURS if self.is_open_cell((r + dr, c + dc))),
            key=lambda rc: dist[rc] if dist[rc] >= 0 else 1 << 30,
        )

    def shortest_path(self, start_cell, goal_cell) -> list[tuple[int, int]]:
        """Cells of a shortest four-connected path from start to goal, both included."""
        path = [(int(start_cell[0]), int(start_cell[1]))]
        goal = (int(goal_cell[0]), int(goal_cell[1]))
        while path[-1] != goal:
            path.append(self.next_cell(path[-1], goal))
        return path

    def path_length_cells(self, start_xy, goal_xy) -> int:
        """Number of moves of the grid shortest path between the cells of two world points."""
        s, g = self.world_to_cell(start_xy), self.world_to_cell(goal_xy)
        return int(self.distance_field(g)[tuple(s)])


@dataclass(frozen=True)
class NearestFree:
    """The free point nearest to a query point (``MazeGeometry.nearest_free_point``)."""

    xy: np.ndarray      # (x, y) in the world frame
    distance: float     # from the query point, meters (0: the query point is free)


def _signed_box_distance(p: np.ndarray, centre: np.ndarray, half: float) -> np.ndarray:
    """Signed distance from points to axis-aligned squares (negative inside)."""
    d = np.abs(p - centre) - half
    outside = np.linalg.norm(np.maximum(d, 0.0), axis=-1)
    inside = np.minimum(np.max(d, axis=-1), 0.0)
    return outside + inside


def _point_segment_distance(x: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    d = q - p
    denom = np.maximum(np.sum(d * d, axis=-1), 1e-18)
    t = np.clip(np.sum((x - p) * d, axis=-1) / denom, 0.0, 1.0)
    return np.linalg.norm(p + t[..., None] * d - x, axis=-1)


def _segment_box_distance(p: np.ndarray, q: np.ndarray, centre: np.ndarray, half: float):
    """(distance, enters) between segments p->q and squares; enters: the segment has interior points.

    Two disjoint convex shapes are closest at a vertex of one of them, so the distance is the
    least of: each endpoint to the square, each square corner to the segment.
    """
    lo, hi = centre - half, centre + half
    d = q - p
    t0 = np.zeros(len(p))
    t1 = np.ones(len(p))
    parallel_outside = np.zeros(len(p), dtype=bool)
    for ax in range(2):
        small = np.abs(d[:, ax]) < 1e-12
        parallel_outside |= small & ((p[:, ax] <= lo[:, ax]) | (p[:, ax] >= hi[:, ax]))
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo[:, ax] - p[:, ax]) / d[:, ax]
            tb = (hi[:, ax] - p[:, ax]) / d[:, ax]
        ta, tb = np.where(small, -np.inf, np.minimum(ta, tb)), np.where(small, np.inf, np.maximum(ta, tb))
        t0, t1 = np.maximum(t0, ta), np.minimum(t1, tb)
    # Strict inequality: a segment that only touches a face or a corner does not cross the wall.
    enters = ~parallel_outside & (t0 < t1)
    dist = np.minimum(_signed_box_distance(p, centre, half), _signed_box_distance(q, centre, half))
    dist = np.maximum(dist, 0.0)
    for sx in (-1.0, 1.0):
        for sy in (-1.0, 1.0):
            corner = centre + half * np.array([sx, sy])
            dist = np.minimum(dist, _point_segment_distance(corner, p, q))
    return np.where(enters, 0.0, dist), enters
