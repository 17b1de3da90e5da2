
from rgg_ros.evaluation.episodes import EvalConfig, evaluate
from rgg_ros.evaluation.expert_planner import ExpertPlanner
from rgg_ros.planner_factory import make_planner
from rgg_ros.planner_config import PlannerConfig, SamplerConfig, SelectionConfig


def test_expert_plans_score_and_touch_no_wall():
    planner = ExpertPlanner("maze2d-umaze", horizon=128, stride=4)
    res = evaluate(planner, EvalConfig("maze2d-umaze", episodes=6, seed=0, batch_size=3), progress=False)
    assert res["episodes"] == 6 and len(res["per_episode"]) == 6
    assert res["success_rate"] == 1.0 and res["artifact_rate"] == 0.0
    assert res["score"]["mean"] > 50
    for key in ("env", "planner", "seed", "own_score", "collision_rate", "latency_ms"):
        assert key in res


def test_rejection_draws_plans_above_b_again_and_reports_it(tiny_bundle_with_gap):
    def run(max_replans):
        cfg = PlannerConfig(method="rgg", sampler=SamplerConfig("ddim", 2),
                            selection=SelectionConfig(n_samples=2, gap_threshold=1e-9, max_replans=max_replans))
        planner = make_planner(tiny_bundle_with_gap, cfg)
        return evaluate(planner, EvalConfig("maze2d-umaze", episodes=3, seed=0, batch_size=3, n_samples=2),
                        progress=False)

    off, on = run(0), run(2)
    assert "attempts" not in off["per_episode"][0] and off["selection"]["max_replans"] == 0
    # b is below any gap: every plan is drawn 3 times, kept at its lowest gap, and still rejected
    assert [e["attempts"] for e in on["per_episode"]] == [3, 3, 3] and on["rejected_rate"] == 1.0
    for a, b in zip(off["per_episode"], on["per_episode"]):
        assert b["predicted_gap"] <= a["predicted_gap"]
