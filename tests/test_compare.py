"""``legible compare``: a planner against a reference on the same held-out scenes, paired by
(viewpoint, scene seed), from the CSVs ``legible evaluate`` writes."""

import csv
import math

import pytest
from typer.testing import CliRunner

from app.cli import app
from planners.compare import ComparisonError, paired_comparison, read_evaluation, scene_breakdown
from planners.evaluate import ROW_FIELDS, EvaluationConfig, evaluate, write_csv
from robot.scenario import Scenario
from robot.viewpoint import Viewpoint


@pytest.fixture(scope="module")
def evaluations(tmp_path_factory):
    """Two real evaluations written apart: the expert on 3 scenes per view, the straight reach on 2."""
    folder = tmp_path_factory.mktemp("compare")
    expert = evaluate(EvaluationConfig(episodes=3, planners=("expert",)), progress=False)
    straight = evaluate(EvaluationConfig(episodes=2, planners=("straight",)), progress=False)
    return (write_csv(expert.rows, folder / "expert.csv", ROW_FIELDS),
            write_csv(straight.rows, folder / "straight.csv", ROW_FIELDS))


def test_the_comparison_pairs_the_same_scenes_of_two_evaluations(evaluations):
    expert_csv, straight_csv = evaluations
    expert, straight = read_evaluation(expert_csv), read_evaluation(straight_csv)
    comparison = paired_comparison(straight, "straight", expert, "expert")
    assert [row["viewpoint"] for row in comparison] == ["side", "top"]
    for row in comparison:
        ours = {r["seed"]: float(r["legibility_to_goal_equal"]) for r in straight if r["viewpoint"] == row["viewpoint"]}
        theirs = {r["seed"]: float(r["legibility_to_goal_equal"]) for r in expert if r["viewpoint"] == row["viewpoint"]}
        differences = [ours[seed] - theirs[seed] for seed in ours]  # the expert's third scene has no partner
        assert row["pairs"] == 2 and row["unpaired"] == 0
        assert row["difference"] == pytest.approx(sum(differences) / 2)
        assert row["standard_error"] == pytest.approx(abs(differences[0] - differences[1]) / 2)
        assert row["planner_mean"] - row["reference_mean"] == pytest.approx(row["difference"])
        assert row["difference"] < 0  # the straight reach is less legible than the expert's path
        assert row["success_rate"] == 1.0


def _rows(planner, values, view="side"):
    return [{"planner": planner, "viewpoint": view, "seed": str(10_000 + i), "success": str(v != ""),
             "legibility_to_goal_equal": v} for i, v in enumerate(values)]


def test_episodes_without_the_metric_are_left_out_and_counted():
    comparison = paired_comparison(_rows("a", ["0.7", "", "0.6", "0.5"]), "a", _rows("b", ["0.6", "0.6", "", "0.4"]), "b")
    (row,) = comparison
    assert row["pairs"] == 2 and row["unpaired"] == 2
    assert row["difference"] == pytest.approx(0.1) and row["standard_error"] == pytest.approx(0.0)
    assert row["success_rate"] == 0.75
    (single,) = paired_comparison(_rows("a", ["0.7"]), "a", _rows("b", ["0.6"]), "b")
    assert single["difference"] == pytest.approx(0.1) and math.isnan(single["standard_error"])


def test_pairs_played_under_a_slowed_time_law_are_paired_and_counted():
    ours = _rows("a", ["0.7", "0.6", "0.5"])
    theirs = _rows("b", ["0.6", "0.6", ""])
    for row, scale in zip(ours, ("1.0", "1.17", "1.3"), strict=True):
        row["equal_time_scale"] = scale
    (row,) = paired_comparison(ours, "a", theirs, "b")
    # the third is left out (no reference value), so only the second counts as slowed
    assert row["pairs"] == 2 and row["slowed"] == 1 and row["unpaired"] == 1
    assert row["difference"] == pytest.approx(0.05)
    # a native metric does not depend on the time law: nothing is counted
    (native,) = paired_comparison([{**r, "legibility_to_goal": r["legibility_to_goal_equal"]} for r in ours], "a",
                                  [{**r, "legibility_to_goal": r["legibility_to_goal_equal"]} for r in theirs], "b",
                                  metric="legibility_to_goal")
    assert native["slowed"] == 0
    # CSVs from before the column existed pair as they are
    (old,) = paired_comparison(_rows("a", ["0.7"]), "a", _rows("b", ["0.6"]), "b")
    assert old["slowed"] == 0


def test_what_cannot_be_compared_is_refused_saying_why(evaluations, tmp_path):
    expert_csv, _ = evaluations
    expert = read_evaluation(expert_csv)
    with pytest.raises(ComparisonError, match="no sac episodes .*it holds: expert"):
        paired_comparison(expert, "sac", expert, "expert")
    with pytest.raises(ComparisonError, match="share no scene"):
        paired_comparison(_rows("a", ["0.7"], view="top"), "a", _rows("b", ["0.7"]), "b")
    with pytest.raises(ComparisonError, match="twice for scene 10000"):
        paired_comparison(_rows("a", ["0.7", "0.6"]) * 2, "a", _rows("b", ["0.7"]), "b")
    with pytest.raises(ComparisonError, match="no peak_speed column"):
        paired_comparison(expert, "expert", expert, "expert", metric="peak_speed")
    with pytest.raises(ComparisonError, match="does not exist"):
        read_evaluation(tmp_path / "missing.csv")
    summary = tmp_path / "x_summary.csv"
    summary.write_text("planner,viewpoint,episodes\nexpert,side,3\n")
    with pytest.raises(ComparisonError, match="not a per-episode evaluation"):
        read_evaluation(summary)


def test_equal_timing_figures_taken_at_different_arrival_times_are_refused(evaluations):
    expert_csv, _ = evaluations
    expert = read_evaluation(expert_csv)
    assert {row["equal_arrival_time"] for row in expert} == {"2.4"}  # every row records the time law's arrival
    later = evaluate(EvaluationConfig(episodes=1, planners=("straight",), equal_arrival_time=3.0), progress=False)
    slower = [{k: str(v) for k, v in row.items()} for row in later.rows]
    with pytest.raises(ComparisonError, match=r"arriving at 3 s, of expert at 2.4 s: .*same --arrival-time"):
        paired_comparison(slower, "straight", expert, "expert")
    # a metric the time law does not touch still pairs, and so does a file from before the column
    (native, _) = paired_comparison(slower, "straight", expert, "expert", metric="path_length")
    assert native["pairs"] == 1
    undated = [{k: v for k, v in row.items() if k != "equal_arrival_time"} for row in slower]
    assert paired_comparison(undated, "straight", expert, "expert")[0]["pairs"] == 1


def test_the_cli_prints_and_writes_the_comparison(evaluations, tmp_path):
    expert_csv, straight_csv = evaluations
    out = tmp_path / "comparison.csv"
    result = CliRunner().invoke(app, ["compare", str(straight_csv), "-p", "straight", "--against", str(expert_csv),
                                      "--out", str(out)], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    assert "straight minus expert" in result.output and "side" in result.output
    written = list(csv.DictReader(out.open()))
    assert [row["viewpoint"] for row in written] == ["side", "top"] and written[0]["pairs"] == "2"
    # the same file on both sides: the expert against itself is exactly level
    result = CliRunner().invoke(app, ["compare", str(expert_csv), "-p", "expert"], env={"COLUMNS": "200"})
    assert result.exit_code == 0 and "+0.0000" in result.output
    result = CliRunner().invoke(app, ["compare", str(expert_csv), "-p", "bc"], env={"COLUMNS": "200"})
    assert result.exit_code != 0 and "no bc episodes" in result.output


def test_each_side_names_its_policy_and_two_policies_in_one_file_are_refused():
    """A row records the policy it ran; the comparison names each side's, and refuses a file whose
    episodes of one planner ran two policies (say, two seeds' CSVs joined), which would pair
    scenes of different policies as one planner. A CSV from before the column pairs as it is."""
    seed0 = [{**row, "policy": "data/sac-v1/seed0/policy.zip"} for row in _rows("sac", ["0.7", "0.6"])]
    seed1 = [{**row, "policy": "data/sac-v1/seed1/policy.zip"} for row in _rows("sac", ["0.6", "0.5"])]
    (row,) = paired_comparison(seed1, "sac", seed0, "sac")
    assert (row["planner_policy"], row["reference_policy"]) == ("data/sac-v1/seed1/policy.zip",
                                                                  "data/sac-v1/seed0/policy.zip")
    assert row["difference"] == pytest.approx(-0.1)
    joined = seed0[:1] + [{**seed1[1]}]
    with pytest.raises(ComparisonError, match="2 policies .*seed0.*seed1"):
        paired_comparison(joined, "sac", _rows("expert", ["0.7", "0.7"]), "expert")
    (old,) = paired_comparison(_rows("sac", ["0.7"]), "sac", _rows("expert", ["0.6"]), "expert")
    assert old["planner_policy"] == "" and old["difference"] == pytest.approx(0.1)


def test_evaluate_records_the_policy_of_a_learned_planner_and_none_for_code(tmp_path):
    result = evaluate(EvaluationConfig(episodes=1, planners=("expert", "sac"), viewpoints=("top",)), progress=False)
    assert {row["planner"]: row["policy"] for row in result.rows} == {"expert": "", "sac": "data/sac-v1/seed0/policy.zip"}
    text = write_csv(result.rows, tmp_path / "rows.csv", ROW_FIELDS).read_text()
    assert "data/sac-v1/seed0/policy.zip" in text
    assert {row["planner"]: row["policy"] for row in result.summary} == {"expert": "",
                                                                      "sac": "data/sac-v1/seed0/policy.zip"}


def test_the_command_says_which_side_ran_which_policy_when_both_share_a_name(tmp_path):
    """Two seeds of one planner compared: the caption names the planner's and the reference's policy."""
    fields = ("planner", "viewpoint", "seed", "success", "legibility_to_goal_equal", "policy")
    seed0 = [{**row, "policy": "data/sac-v1/seed0/policy.zip"} for row in _rows("sac", ["0.7", "0.6"])]
    seed1 = [{**row, "policy": "data/sac-v1/seed1/policy.zip"} for row in _rows("sac", ["0.6", "0.5"])]
    paths = [write_csv(rows, tmp_path / f"{name}.csv", fields) for name, rows in (("s0", seed0), ("s1", seed1))]
    result = CliRunner().invoke(app, ["compare", str(paths[1]), "-p", "sac", "--against", str(paths[0]),
                                      "--reference", "sac"], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())
    assert "sac (planner): data/sac-v1/seed1/policy.zip" in text
    assert "sac (reference): data/sac-v1/seed0/policy.zip" in text


def test_the_breakdown_splits_each_view_s_pairs_by_a_quantity_of_the_scene(evaluations):
    expert_csv, straight_csv = evaluations
    expert, straight = read_evaluation(expert_csv), read_evaluation(straight_csv)
    whole = {row["viewpoint"]: row for row in paired_comparison(straight, "straight", expert, "expert")}
    shares = scene_breakdown(straight, "straight", expert, "expert", by="goal_x", bins=2)
    assert [(row["viewpoint"], row["pairs"]) for row in shares] == [("side", 1), ("side", 1), ("top", 1), ("top", 1)]
    for view in ("side", "top"):
        mine = [row for row in shares if row["viewpoint"] == view]
        # the shares hold every pair once, ordered by the scene's goal x as the scene was drawn
        goal_x = sorted(Scenario.sample(10_000 + i, viewpoint=Viewpoint.parse(view)).goal[0] for i in range(2))
        assert [row["low"] for row in mine] == pytest.approx(goal_x)
        assert sum(r["difference"] * r["pairs"] for r in mine) / whole[view]["pairs"] == pytest.approx(
            whole[view]["difference"])
    with pytest.raises(ComparisonError, match="cannot break down by 'colour'.*goal_x"):
        scene_breakdown(straight, "straight", expert, "expert", by="colour")
    result = CliRunner().invoke(app, ["compare", str(straight_csv), "-p", "straight", "--against", str(expert_csv),
                                      "--by", "separation", "--bins", "2"])
    assert result.exit_code == 0, result.output
    assert "by separation" in result.output
