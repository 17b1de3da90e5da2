"""D4RL-layout hdf5 files, written with h5py, read into our rows."""
import numpy as np
import pytest

from rgg_ros.datasets.maze_frames import d4rl_positions_to_world
from rgg_ros.datasets.resolve import resolve_foreign
from rgg_ros.datasets.source import parse_source

from .conftest import write_hdf5


def test_a_hopper_file_becomes_our_npz_with_the_env_from_its_name(hopper_hdf5, hopper_arrays, tmp_path):
    from sim_bridge.data.locomotion_datasets import load_locomotion_dataset

    resolved = resolve_foreign(parse_source(f"d4rl:{hopper_hdf5}"), root=tmp_path / "imported")
    assert resolved.env == "hopper-medium" and resolved.reference is None     # scores: D4RL's table
    arrays, _ = load_locomotion_dataset(resolved.path)
    for key in ("observations", "actions", "rewards", "terminals", "timeouts", "next_observations"):
        np.testing.assert_array_equal(arrays[key], hopper_arrays[key], err_msg=key)


def test_a_file_cut_mid_episode_ends_with_a_time_out(tmp_path, hopper_arrays):
    cut = {k: v[:-3] for k, v in hopper_arrays.items()}
    assert not (cut["terminals"][-1] or cut["timeouts"][-1])
    path = write_hdf5(tmp_path / "hopper-medium-v2.hdf5", cut)
    resolved = resolve_foreign(parse_source(f"d4rl:{path}"), root=tmp_path / "imported")
    from sim_bridge.data.locomotion_datasets import load_locomotion_dataset

    timeouts = load_locomotion_dataset(resolved.path)[0]["timeouts"]
    assert timeouts[-1] and timeouts[:-1].sum() == cut["timeouts"].sum()


def test_d4rl_maze_frame_maps_its_cells_onto_ours():
    from rgg_ros.tasks.maze_geometry import MazeGeometry

    g = MazeGeometry("maze2d-large")
    cells = np.array([g.spec.goal_cell, (1, 1), (3, 10)], dtype=float)   # D4RL: cell (i, j) at (i, j)
    np.testing.assert_allclose(d4rl_positions_to_world(cells, "maze2d-large"), g.cell_to_world(cells))
    np.testing.assert_allclose(d4rl_positions_to_world(cells[:1], "maze2d-large"), [[3.5, -3.0]])   # docs' goal


def test_a_maze_file_in_d4rls_frame_reads_back_in_ours(tmp_path, umaze_episodes):
    from sim_bridge.data.dataset_io import load_dataset

    _, buffers = umaze_episodes
    world = np.concatenate([b.observations["observation"][:-1] for b in buffers])
    goals = np.concatenate([b.observations["desired_goal"][:-1] for b in buffers])
    actions = np.concatenate([b.actions for b in buffers])
    n, rows, cols = len(world), 5, 5
    # ours -> D4RL's: i = rows/2 - 0.5 - y, j = x - 0.5 + cols/2; vectors (vx, vy) -> (-vy, vx)
    to_d4rl = lambda xy: np.stack([rows / 2 - 0.5 - xy[:, 1], xy[:, 0] - 0.5 + cols / 2], axis=1)  # noqa: E731
    rot = lambda v: np.stack([-v[:, 1], v[:, 0]], axis=1)  # noqa: E731
    timeouts = np.zeros(n, bool)
    timeouts[np.cumsum([len(b.actions) for b in buffers]) - 1] = True
    path = write_hdf5(tmp_path / "maze2d-umaze-v1.hdf5", {
        "observations": np.concatenate([to_d4rl(world[:, :2]), rot(world[:, 2:])], axis=1),
        "actions": rot(actions), "rewards": np.zeros(n), "terminals": np.zeros(n, bool), "timeouts": timeouts,
        "infos/goal": to_d4rl(goals), "infos/qpos": to_d4rl(world[:, :2])})
    resolved = resolve_foreign(parse_source(f"d4rl:{path}"), root=tmp_path / "imported")
    arrays, _ = load_dataset(resolved.path)
    np.testing.assert_allclose(arrays["observations"], world, atol=1e-5)
    np.testing.assert_allclose(arrays["actions"], actions, atol=1e-6)
    np.testing.assert_allclose(arrays["infos/goal"], goals, atol=1e-5)
    # the same file read as if it were in our frame puts the ball in walls: refused, not trained on
    write_hdf5(tmp_path / "maze2d-large-v1.hdf5", {"observations": np.concatenate([world, world]),
                                                     "actions": np.concatenate([actions, actions]),
                                                     "rewards": np.zeros(2 * n), "terminals": np.zeros(2 * n, bool),
                                                     "timeouts": np.concatenate([timeouts, timeouts]),
                                                     "infos/goal": np.concatenate([goals, goals])})
    with pytest.raises(ValueError, match="states lie outside the map or inside a wall of maze2d-large"):
        resolve_foreign(parse_source(f"d4rl:{tmp_path / 'maze2d-large-v1.hdf5'}"), root=tmp_path / "imported")


@pytest.mark.parametrize("damage, message", [
    (lambda a: {k: v for k, v in a.items() if k != "next_observations"}, "no 'next_observations' array"),
    (lambda a: {**a, "rewards": a["rewards"][:-5]}, "'rewards' has .* rows, observations .* \\(truncated\\?\\)"),
    (lambda a: {**a, "observations": a["observations"][:, :8], "next_observations": a["next_observations"][:, :8]},
     "observations of size 8 and actions of size 3, hopper-medium has 11 and 3"),
    (lambda a: {k: v for k, v in a.items() if k != "timeouts"}, "missing arrays \\['timeouts'\\]"),
])
def test_a_malformed_file_is_refused_naming_the_problem(tmp_path, hopper_arrays, damage, message):
    path = write_hdf5(tmp_path / "hopper-medium-v2.hdf5", damage(hopper_arrays))
    with pytest.raises(ValueError, match=message):
        resolve_foreign(parse_source(f"d4rl:{path}"), root=tmp_path / "imported")


def test_a_truncated_file_or_an_unnamed_env_is_refused_by_name(tmp_path, hopper_hdf5):
    cut = tmp_path / "cut" / "hopper-medium-v2.hdf5"
    cut.parent.mkdir()
    cut.write_bytes(hopper_hdf5.read_bytes()[:3000])
    with pytest.raises(ValueError, match="truncated or not an hdf5 file"):
        resolve_foreign(parse_source(f"d4rl:{cut}"), root=tmp_path / "imported")
    mine = tmp_path / "mine.hdf5"
    mine.write_bytes(hopper_hdf5.read_bytes())
    with pytest.raises(ValueError, match="names none of our envs .* pass --env"):
        resolve_foreign(parse_source(f"d4rl:{mine}"), root=tmp_path / "imported")
    assert resolve_foreign(parse_source(f"d4rl:{mine}"), env="hopper-medium", root=tmp_path / "imported").env == \
        "hopper-medium"
    with pytest.raises(FileNotFoundError, match="hdf5 file not found"):
        resolve_foreign(parse_source(f"d4rl:{tmp_path / 'absent.hdf5'}"), root=tmp_path)
