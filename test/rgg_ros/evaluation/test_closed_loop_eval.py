import json

from rgg_ros.cli.main import main


def test_rgg_eval_runs_the_closed_loop_protocol_on_a_locomotion_bundle(tiny_hopper_bundle, in_hopper_data_dir, capsys):
    out = in_hopper_data_dir / "r.json"
    rc = main(["eval", "--env", "hopper-medium", "--bundle", str(tiny_hopper_bundle), "--planner", "diffuser",
               "--episodes", "2", "--max-steps", "3", "--n-steps", "2", "--n-samples", "2", "--out", str(out),
               "--no-progress"])
    assert rc == 0
    r = json.loads(out.read_text())
    assert r["episodes"] == 2 and [e["seed"] for e in r["per_episode"]] == [0, 1]
    assert {"score", "fall_rate", "dynamic_error", "infeasible_plan_rate", "dynamics_check"} <= set(r)
    assert "score_strict_walls" not in r and r["value_bundle"]
    # the domain's defaults: hopper-medium's Diffuser guides once at twice Diffuser's 0.1
    assert (r["guidance"]["alpha"], r["guidance"]["n_guide_steps"]) == (0.2, 1) and r["selection"]["n_samples"] == 2
    assert all(1 <= e["steps"] <= 3 for e in r["per_episode"])
    assert r["dynamics_check"]["threshold"] > 0
    printed = capsys.readouterr().out
    assert "falls" in printed and "dynamic error" in printed and "ms per control step" in printed
