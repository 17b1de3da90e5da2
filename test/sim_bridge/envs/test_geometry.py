import numpy as np
import pytest

from rgg_ros.tasks.maze_geometry import MazeGeometry
from rgg_ros.tasks.maze_maps import MAZE_SPECS, get_maze_spec


@pytest.fixture(scope="module")
def large():
    return MazeGeometry("maze2d-large")


def test_layouts_match_gymnasium_robotics():
    from gymnasium_robotics.envs.maze import maps

    ours = {"maze2d-umaze": maps.U_MAZE, "maze2d-medium": maps.MEDIUM_MAZE, "maze2d-large": maps.LARGE_MAZE}
    for name, theirs in ours.items():
        assert MazeGeometry(name).grid.tolist() == theirs, name


@pytest.mark.parametrize("name,cell,xy", [
    ("maze2d-umaze", (1, 1), (-1.0, 1.0)),
    ("maze2d-medium", (6, 6), (2.5, -2.5)),
    ("maze2d-large", (7, 9), (3.5, -3.0)),
])
def test_d4rl_goal_cells_are_open_and_where_documented(name, cell, xy):
    g = MazeGeometry(name)
    assert get_maze_spec(name).goal_cell == cell
    assert g.is_open_cell(cell)
    np.testing.assert_allclose(g.cell_to_world(cell), xy)


def test_cell_world_round_trip_over_the_whole_map():
    for name in MAZE_SPECS:
        g = MazeGeometry(name)
        cells = np.argwhere(np.ones_like(g.grid))
        centres = g.cell_to_world(cells)
        np.testing.assert_array_equal(g.world_to_cell(centres), cells)
        # a point 0.49 off the centre is still in the same cell
        np.testing.assert_array_equal(g.world_to_cell(centres + 0.49), cells)


def test_cell_size_one_and_map_bounds(large):
    assert large.bounds == (-6.0, 6.0, -4.5, 4.5)
    np.testing.assert_allclose(large.cell_to_world((0, 0)), (-5.5, 4.0))


def test_in_wall(large):
    wall_centre = large.cell_to_world((0, 0))
    open_centre = large.cell_to_world((1, 1))
    assert large.in_wall(wall_centre)
    assert not large.in_wall(open_centre)
    # (1, 1) is bordered by the wall (1, 0) on its left, whose face is at x = -5.0
    near_face = np.array([-5.0 + 0.05, open_centre[1]])
    assert large.in_wall(near_face, radius=0.1)
    assert not large.in_wall(near_face, radius=0.0)
    assert large.in_wall(np.array([100.0, 0.0]), radius=0.0)  # outside the map
    batch = large.in_wall(np.stack([wall_centre, open_centre]))
    assert batch.tolist() == [True, False]


def test_segment_hits_wall_hand_picked(large):
    c = large.cell_to_world
    # straight through the wall cell (1, 5) between the open cells (1, 4) and (1, 6)
    assert large.segment_hits_wall(c((1, 4)), c((1, 6)))
    # along the open corridor of row 1
    assert not large.segment_hits_wall(c((1, 1)), c((1, 4)))
    # a diagonal from open (1, 2) to open (3, 1) clips the wall (2, 2)
    assert large.segment_hits_wall(c((1, 2)), c((3, 1)))
    # the same trip down the open column 1 does not
    assert not large.segment_hits_wall(c((1, 1)), c((3, 1)))
    # touching a wall face exactly is no crossing; 0.05 from it is a hit for the ball's radius
    face_y = c((1, 1))[1] - 0.5  # bottom face of row 1 over the wall cell (2, 2)
    p, q = np.array([c((1, 2))[0] - 0.3, face_y]), np.array([c((1, 2))[0] + 0.3, face_y])
    assert not large.segment_hits_wall(p, q)
    p2, q2 = p + [0, 0.05], q + [0, 0.05]
    assert not large.segment_hits_wall(p2, q2)
    assert large.segment_hits_wall(p2, q2, radius=0.1)
    # a segment that only touches a wall corner does not cross it
    corner = c((2, 2)) + [0.5, 0.5]  # top-right corner of wall (2, 2); open (1, 3) lies beyond it
    assert not large.segment_hits_wall(corner, corner + [0.3, 0.3])
    # from open (1, 2) across the corner into wall (2, 3)
    assert large.segment_hits_wall(corner + [-0.3, 0.3], corner + [0.3, -0.3])


def test_segment_hits_wall_is_vectorized(large):
    c = large.cell_to_world
    p = np.stack([c((1, 4)), c((1, 1))])[None].repeat(3, axis=0)
    q = np.stack([c((1, 6)), c((1, 4))])[None].repeat(3, axis=0)
    assert large.segment_hits_wall(p, q).tolist() == [[True, False]] * 3


def test_shortest_path_umaze():
    g = MazeGeometry("maze2d-umaze")
    path = g.shortest_path((3, 1), (1, 1))
    assert path == [(3, 1), (3, 2), (3, 3), (2, 3), (1, 3), (1, 2), (1, 1)]
    assert g.path_length_cells(g.cell_to_world((3, 1)), g.cell_to_world((1, 1))) == 6
    with pytest.raises(ValueError, match="not an open cell"):
        g.shortest_path((0, 0), (1, 1))


def test_plan_crossings_checks_each_transition_of_batched_plans(large):
    rng = np.random.default_rng(0)
    plans = rng.uniform(-5, 5, size=(3, 2, 7, 4))  # (tasks, candidates, knots, x y vx vy)
    got = large.plan_crossings(plans, radius=0.1)
    assert got.shape == (3, 2, 6)
    want = large.segment_hits_wall(plans[..., :-1, :2], plans[..., 1:, :2], radius=0.1)
    assert np.array_equal(got, want) and got.any() and not got.all()
    cell = large.cell_to_world((1, 1))
    assert not large.plan_crossings(np.stack([cell, cell + 0.05]))[0]
