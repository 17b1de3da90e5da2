"""The stacked-pair classifier: its labels, what training it does to J, its bundle, and J's goals."""
import numpy as np
import pytest
import torch

from rgg_ros.bundle import BundleError
from rgg_ros.diffusion.normalizers import normalizer_from_dict
from rgg_ros.domains import domain_for
from rgg_ros.domains.stacking_pairs import (PAIR_INDEX, PAIRS, PairClassifier, PairClassifierConfig, PairGoalValue,
                                              load_pair_classifier, load_pair_goal_value, pair_labels,
                                              save_pair_bundle)
from rgg_ros.training.stacking_pairs_training import demonstration_of, holdout_split, train_pair_classifier, window_rows
from rgg_ros.planner_factory import load_diffusion_bundle, make_planner
from rgg_ros.training.trainer import TrainConfig
from rgg_ros.tasks.stacking_spec import stacked_on

TINY = PairClassifierConfig(hidden_dims=(32, 32), time_dim=16)


@pytest.fixture(scope="module")
def arrays(tiny_stacking_data):
    return domain_for("kuka-stacking-conditional").read_dataset(tiny_stacking_data)[0]


@pytest.fixture(scope="module")
def trained(tiny_conditional_stacking_bundle, tiny_stacking_data, tmp_path_factory):
    """A tiny classifier trained 400 steps on the two demonstrations (about a second)."""
    base = load_diffusion_bundle(tiny_conditional_stacking_bundle)
    root = tmp_path_factory.mktemp("pairs")
    cfg = TrainConfig(steps=400, batch_size=64, learning_rate=3e-3, checkpoint_every=400, ema_start=0, ema_every=1,
                      ema_decay=0.9)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)      # a module fixture runs before the per-test one-thread fixture
    try:
        result, bundle, metrics = train_pair_classifier(base, tiny_stacking_data, cfg, root / "run",
                                                        root / "tiny-pairs", cfg=TINY, progress=False)
    finally:
        torch.set_num_threads(threads)
    assert result.finished and bundle is not None
    return base, bundle, metrics


def test_the_labels_are_the_tasks_stacked_on_at_the_windows_final_knot(arrays):
    states = arrays["observations"].astype(np.float64)
    labels, on = pair_labels(states), stacked_on(states)
    for k, (upper, lower) in enumerate(PAIRS):
        np.testing.assert_array_equal(labels[:, k], on[:, upper, lower])
    assert len(PAIRS) == 12 and PAIRS[0] == (0, 1) and PAIR_INDEX[3, 2] == 11
    assert labels.sum(axis=1).max() == 6    # a whole tower: each block is "on" every block below it
    windows = domain_for("kuka-stacking-conditional").training_windows(arrays, _config(knots=32, stride=4))
    rows = window_rows(windows, -1)
    np.testing.assert_array_equal(rows, windows.starts + 4 * 31)
    np.testing.assert_array_equal(states[rows], windows.windows(np.arange(len(windows)))[:, -1])
    train, held = holdout_split(windows, arrays["timeouts"], seed=0)
    assert len(train) and len(held) and not set(train) & set(held)


def _config(knots, stride):
    class C:
        pass

    c = C()
    c.knots, c.stride = knots, stride
    return c


def _plan(base, first, last, knots):
    """A normalized plan that holds ``first`` and ends at ``last`` (world-unit states)."""
    norm = normalizer_from_dict(base.config.normalizer)
    world = np.repeat(first[None], knots, 0)
    world[-1] = last
    return torch.from_numpy(norm.normalize(world.astype(np.float32)))


def test_a_trained_classifier_raises_j_for_a_plan_that_stacks_the_goal_pair(trained, arrays):
    base, bundle, metrics = trained
    value, value_id = load_pair_goal_value(bundle, base, normalizer_from_dict(base.config.normalizer))
    assert value_id.startswith("pair-classifier:")
    states = arrays["observations"].astype(np.float64)
    windows = domain_for(base.config.env).training_windows(arrays, base.config)
    train, _ = holdout_split(windows, arrays["timeouts"], seed=0)          # the split the training used
    demo = int(demonstration_of(windows.starts[train[:1]], arrays["timeouts"])[0])
    rows = np.arange(384 * demo, 384 * (demo + 1))
    # the demonstration's second pair, asked for first: apart until its second move, stacked after
    goal = arrays["infos/goal_order"][rows[0]].astype(int)[[1, 2, 0, 3]]
    on = stacked_on(states[rows])[:, goal[1], goal[0]]
    ends = np.arange(len(rows)) >= 124                 # rows that end a training window (31 knots x 4 in)
    stacked, apart = rows[on & ends][-1], rows[~on & ends][-1]
    start = states[rows[0]]
    x = torch.stack([_plan(base, start, states[stacked], base.config.knots),
                     _plan(base, start, states[apart], base.config.knots)])
    value.bind_goals([goal, goal])
    j = value(x, torch.zeros(2, dtype=torch.long))
    assert float(j[0]) > float(j[1]) + 0.5 and float(j[0]) > np.log(0.5)
    bands = metrics["holdout_by_t"]            # one held-out demonstration of another order: reported, not judged
    assert list(bands)[0] == "t0-0" and all(0.0 <= b["accuracy"] <= 1.0 for b in bands.values())


def test_j_reads_each_plans_own_goal_and_is_zero_once_the_order_stands(tiny_conditional_stacking_bundle, arrays):
    base = load_diffusion_bundle(tiny_conditional_stacking_bundle)
    torch.manual_seed(0)
    clf = PairClassifier(TINY).eval()
    norm = normalizer_from_dict(base.config.normalizer)
    value = PairGoalValue(clf, norm)
    states = arrays["observations"].astype(np.float64)
    goal = arrays["infos/goal_order"][0].astype(int)
    tower = states[383]                                   # the end of demonstration 0: the whole order stands
    x = torch.stack([_plan(base, states[0], tower, 32)] * 3 + [_plan(base, tower, tower, 32)])
    goals = np.array([goal, goal[[1, 0, 2, 3]], goal[[2, 3, 0, 1]], goal])
    value.bind_goals(goals)
    t = torch.tensor([0, 3, 5, 0])
    with torch.no_grad():
        j, logits = value(x, t), clf(x[:, -1], t)
    for i in range(3):       # nothing is stacked at the start: each plan's own first goal pair
        k = PAIR_INDEX[goals[i, 1], goals[i, 0]]
        torch.testing.assert_close(j[i], torch.nn.functional.logsigmoid(logits[i, k]))
    assert float(j[3]) == 0.0
    assert len({round(float(v), 6) for v in j[:3]}) == 3
    value.bind_goals(goals[:2])
    with pytest.raises(ValueError, match="goal orders for 4 plans"):
        value(x, t)


def test_a_pair_bundle_round_trips_and_refuses_another_plan_space(trained, tiny_conditional_stacking_bundle,
                                                                  tmp_path):
    base, bundle, _ = trained
    clf, _ = load_pair_classifier(bundle, base)
    x, t = torch.randn(3, 39), torch.tensor([0, 2, 7])
    other = tmp_path / "other-pairs"
    save_pair_bundle(other, clf, "0" * 64, {"command": "test"})
    with pytest.raises(BundleError, match="another plan space"):
        load_pair_classifier(other, base)
    with pytest.raises(BundleError, match="not a pair_classifier"):
        load_pair_classifier(tiny_conditional_stacking_bundle, base)
    save_pair_bundle(tmp_path / "half", clf, "0" * 64, {"command": "test"}, dtype=torch.float16)
    again, _ = load_pair_classifier(bundle, base)
    torch.testing.assert_close(again(x, t), clf(x, t))


def test_the_planner_plans_with_the_classifier_in_place_of_the_exact_objective(trained, tiny_conditional_stacking_bundle,
                                                                              arrays, tiny_bundle):
    base, bundle, _ = trained
    planner = make_planner(tiny_conditional_stacking_bundle, gap_bundle=None, goal_value=str(bundle))
    assert planner.value_bundle_id.startswith("pair-classifier:") and isinstance(planner.value_function, PairGoalValue)
    start, goal = arrays["observations"][0], arrays["infos/goal_order"][0]
    plans = planner.plan_batch(start[None], goal[None], seed=0)
    assert plans[0].value is not None and plans[0].value <= 0.0
    exact = make_planner(tiny_conditional_stacking_bundle, gap_bundle=None)
    assert exact.value_bundle_id.endswith(":task-objective")
    with pytest.raises(ValueError, match="no goal objective"):
        make_planner(tiny_bundle, gap_bundle=None, goal_value=str(bundle))
