"""The nearest free point of a maze, hand-checked on Maze2D-Large and against a dense grid.

Maze2D-Large's cell (r, c) spans x in [c - 6, c - 5], y in [3.5 - r, 4.5 - r]. Wall cell (1, 5)
is the box x in [-1, 0], y in [2.5, 3.5], between open cells (1, 4) and (1, 6); wall (0, 4) lies
above (1, 4). Cell (3, 4) is open with open neighbours (3, 5) and (2, 4) and a wall diagonally
at (2, 5), whose corner is (-1, 1.5).
"""
import math

import numpy as np
import pytest

from rgg_ros.tasks.maze_geometry import FREE_CLEARANCE, MazeGeometry


@pytest.fixture(scope="module")
def large():
    return MazeGeometry("maze2d-large")


def test_a_point_in_a_wall_moves_to_the_face_of_the_nearer_corridor(large):
    near = large.nearest_free_point((-0.9, 3.0))
    assert near.xy == pytest.approx((-1.0 - FREE_CLEARANCE, 3.0), abs=1e-12)
    assert near.distance == pytest.approx(0.1, abs=2e-6)
    far_side = large.nearest_free_point((-0.3, 3.0))
    assert far_side.xy == pytest.approx((FREE_CLEARANCE, 3.0), abs=1e-12)
    assert far_side.distance == pytest.approx(0.3, abs=2e-6)


def test_a_margin_keeps_the_point_that_far_from_every_wall(large):
    # (1, 4) has a wall to its east (x = -1) and above (y = 3.5): the free piece ends at x = -1.1
    near = large.nearest_free_point((-0.9, 3.0), margin=0.1)
    assert near.distance == pytest.approx(0.2, abs=2e-6)
    assert near.xy == pytest.approx((-1.1, 3.0), abs=2e-6)
    assert large.is_free(near.xy, margin=0.1) and not large.is_free(near.xy, margin=0.1 + 2 * FREE_CLEARANCE)


def test_a_point_outside_the_map_moves_into_the_nearest_open_cell(large):
    near = large.nearest_free_point((-1.5, 5.0))
    assert not large.in_map((-1.5, 5.0))
    assert near.xy == pytest.approx((-1.5, 3.5 - FREE_CLEARANCE), abs=1e-12)
    assert near.distance == pytest.approx(1.5, abs=2e-6)


def test_a_point_exactly_on_the_margin_is_free_and_stays(large):
    for xy, margin in (((-1.0, 3.0), 0.0), ((-1.1, 3.0), 0.1)):
        near = large.nearest_free_point(xy, margin=margin)
        assert near.distance == 0.0 and tuple(near.xy) == xy


def test_near_a_convex_wall_corner_the_point_moves_radially_off_the_corner(large):
    # 0.03 m left of and below the corner (-1, 1.5): 0.0424 m from it, inside the 0.1 margin
    near = large.nearest_free_point((-1.03, 1.47), margin=0.1)
    assert near.distance == pytest.approx(0.1 - 0.03 * math.sqrt(2), abs=2e-6)
    assert np.linalg.norm(near.xy - np.array([-1.0, 1.5])) == pytest.approx(0.1, abs=2e-6)


@pytest.mark.parametrize("margin", [0.0, 0.1, 0.3])
def test_no_free_point_of_a_dense_grid_is_nearer(large, margin):
    step = 0.02
    xs, ys = np.meshgrid(np.arange(-6 + step / 2, 6, step), np.arange(-4.5 + step / 2, 4.5, step))
    grid = np.stack([xs.ravel(), ys.ravel()], axis=1)
    free = grid[large.in_map(grid) & ~large.in_wall(grid, radius=margin)]
    rng = np.random.default_rng(3)
    for p in rng.uniform((-7.0, -5.5), (7.0, 5.5), size=(40, 2)):
        near = large.nearest_free_point(p, margin=margin)
        assert large.is_free(near.xy, margin=margin)
        grid_best = np.min(np.linalg.norm(free - p, axis=1))
        assert near.distance <= grid_best + 1e-9, (p, near, grid_best)
        assert near.distance >= grid_best - step, (p, near, grid_best)


def test_a_margin_of_half_a_cell_or_a_point_not_finite_is_refused(large):
    with pytest.raises(ValueError, match="margin 0.5"):
        large.nearest_free_point((0.0, 0.0), margin=0.5)
    with pytest.raises(ValueError, match="not finite"):
        large.nearest_free_point((np.nan, 0.0))
