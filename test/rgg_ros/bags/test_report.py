from rgg_ros.bags.figures import draw_plan_diagnostics
from rgg_ros.bags.reader import BagContents, RecordedStatus
from rgg_ros.bags.report import format_report, plan_rows
from rgg_ros.interface.topics import EPISODE_STATUS_NAME, PLAN_STATUS_NAME, PlanKeys as K


def contents():
    c = BagContents()
    c.statuses = [
        RecordedStatus(1, PLAN_STATUS_NAME, "OK", "plan ready", {
            K.PLAN_ID: "1", K.SOURCE: "goal_pose", K.METHOD: "diffuser", K.PREDICTED_GAP: "unavailable (method diffuser)",
            K.GAP_THRESHOLD: "1.0", K.ARTIFACT_FLAG: "unavailable (method diffuser)", K.LATENCY_MS: "20.5",
            K.REQUEST_LATENCY_MS: "22.0"}),
        RecordedStatus(2, PLAN_STATUS_NAME, "WARN", "gap high", {
            K.PLAN_ID: "2", K.SOURCE: "get_plan", K.METHOD: "rgg", K.PREDICTED_GAP: "1.5000", K.GAP_THRESHOLD: "1.0",
            K.ARTIFACT_FLAG: "true", K.LATENCY_MS: "40.0"}),
        RecordedStatus(3, PLAN_STATUS_NAME, "ERROR", "no plan: goal contains NaN", {K.PLAN_ID: "3", K.SOURCE: "get_plan"}),
        RecordedStatus(4, EPISODE_STATUS_NAME, "OK", "episode 0", {}),
    ]
    c.episodes = [{"episode": 0, "seed": 0, "normalized_score": 120.0, "episode_return": 190.0, "success": True,
                   "wall_contact": False, "first_contact_step": -1}]
    return c


def test_rows_come_from_the_planners_statuses_and_keep_unavailable_apart_from_numbers():
    rows = plan_rows(contents())
    assert [r.plan_id for r in rows] == ["1", "2", "3"]
    assert rows[0].predicted_gap is None and rows[0].flag == "unavailable (method diffuser)"
    assert rows[1].predicted_gap == 1.5 and rows[1].flag == "true" and rows[1].latency_ms == 40.0
    assert rows[2].level == "ERROR" and rows[2].latency_ms is None


def test_report_text_and_figure(tmp_path):
    c = contents()
    text = format_report(c, plan_rows(c))
    assert "3 plan requests: 2 planned, 1 refused (ERROR)" in text and "1 flagged above b" in text
    assert "no plan: goal contains NaN" in text and "episode 1 (seed 0): score 120.0" in text
    png = draw_plan_diagnostics(plan_rows(c), tmp_path / "report.png")
    assert png.stat().st_size > 0


def test_a_closed_loop_episode_reports_its_own_fields():
    from rgg_ros.bags.report import episode_line

    line = episode_line({"episode": 0, "seed": 3, "env": "kuka-stacking", "episode_return": 2.0, "normalized_score": 66.7,
                         "tower_height": 2, "correct_pairs": 1, "steps": 384, "plans_applied": 3})
    assert line == ("episode 1 (seed 3): score 66.7, return 2, steps 384, tower height 2, correct pairs 1, "
                    "plans applied 3")
