"""The planner commands of the ``legible`` CLI, end to end on small inputs."""

import csv
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from app.cli import app
from planners.demos import DemoLibrary, write_recording_csv
from planners.registry import PLANNER_NAMES
from robot.limits import motion_peaks
from robot.trajectory import Trajectory

runner = CliRunner()


def invoke(*args):
    result = runner.invoke(app, list(args))
    return result, " ".join(result.output.replace("│", " ").split())  # rich wraps long lines (in boxes)


def test_plan_writes_trajectory_and_clip(tmp_path):
    out = tmp_path / "expert_top.npz"
    clip = tmp_path / "expert_top.mp4"
    result, output = invoke("plan", "--planner", "expert", "--viewpoint", "top", "--out", str(out), "--clip", str(clip),
                            "--width", "160", "--height", "128", "--fps", "10")
    assert result.exit_code == 0, output
    trajectory = Trajectory.load(out)
    assert trajectory.planner == "expert" and trajectory.success
    assert trajectory.scenario.viewpoint.name == "top"
    assert json.loads(out.with_suffix(".json").read_text())["planner"] == "expert"
    assert clip.exists() and clip.stat().st_size > 1000


@pytest.mark.parametrize("planner", ["straight", "bc"])
def test_plan_other_planners_with_seed(tmp_path, planner):
    out = tmp_path / f"{planner}.npz"
    result, output = invoke("plan", "-p", planner, "--viewpoint", "-90,20", "--seed", "10003", "--out", str(out))
    assert result.exit_code == 0, output
    assert Trajectory.load(out).scenario.seed == 10003


def test_plan_sac_is_within_the_arm_limits(tmp_path):
    """The docs' example: the shipped SAC policy (trained on LegibleReach-v1) moves within the
    xArm6's limits by itself; the trajectory `legible plan` writes says whether it was retimed."""
    out = tmp_path / "sac.npz"
    result, output = invoke("plan", "--planner", "sac", "--viewpoint", "top", "--seed", "9", "--out", str(out))
    assert result.exit_code == 0, output
    trajectory = Trajectory.load(out)
    peaks = motion_peaks(trajectory.times, trajectory.joints, trajectory.tip_positions)
    assert peaks.within_limits and trajectory.success
    retimed = trajectory.metadata["retimed"]
    assert not retimed or retimed["peak_tool_speed_before"] <= 1.0 + 1e-6  # at most touched for acceleration
    # a real reach: the goal is far from where the gripper starts (0.30, 0, 0.30)
    assert np.linalg.norm(np.asarray(trajectory.scenario.goal[:2]) - [0.3, 0.0]) > 0.3
    assert np.sum(np.linalg.norm(np.diff(trajectory.tip_positions, axis=0), axis=1)) > 0.45


def test_plan_rejects_bad_input():
    result, output = invoke("plan", "--planner", "teleport")
    assert result.exit_code != 0 and "choose from" in output
    result, output = invoke("plan", "--viewpoint", "behind")
    assert result.exit_code != 0 and "preset" in output
    result, output = invoke("plan", "-p", "rlmix", "--viewpoint=-45,30", "--out", "/nonexistent/never.npz")
    assert result.exit_code == 2 and "not defined for viewpoint" in output


def test_demos_import_and_train_bc(tmp_path):
    demos = tmp_path / "demos"
    result, output = invoke("demos", "--per-viewpoint", "1", "--out", str(demos))
    assert result.exit_code == 0, output
    assert len(DemoLibrary.load(demos)) == 2
    recording = write_recording_csv(DemoLibrary.load().get(40), tmp_path / "lab_recording.csv")
    result, output = invoke("import-demos", str(recording), "--out", str(demos))
    assert result.exit_code == 0, output
    assert len(DemoLibrary.load(demos)) == 3
    bad = tmp_path / "bad.csv"
    bad.write_text("time,joint1\n0,0\n")
    result, output = invoke("import-demos", str(bad), "--out", str(demos))
    assert result.exit_code == 1 and "missing column" in output and "nothing was imported" in output
    model = tmp_path / "bc"
    result, output = invoke("train", "bc", "--epochs", "3", "--demos", str(demos), "--out", str(model))
    assert result.exit_code == 0, output
    assert (model / "policy.pt").exists() and "final loss" in output
    result, output = invoke("train", "bc", "--epochs", "3", "--demos", str(tmp_path / "none"), "--out", str(model))
    assert result.exit_code == 1 and "legible demos" in output


def test_demos_may_draw_the_goals_near_the_base_more_often(tmp_path):
    """`legible demos --focus-fraction` draws the goals of that share of the --focus-view scenes
    from --focus-goal-x, as `legible train sac` does, and keeps the focus in the set's recipe."""
    demos = tmp_path / "near"
    result, output = invoke("demos", "--per-viewpoint", "2", "--viewpoint", "top", "--no-hard-case", "--seed", "900",
                            "--save-rate", "25", "--focus-fraction", "1", "--focus-goal-x", "0.25,0.32", "--out", str(demos))
    assert result.exit_code == 0, output
    goals = [demo.scenario.goal for demo in DemoLibrary.load(demos).all()]
    assert len(goals) == 2 and all(0.25 <= goal[0] <= 0.32 for goal in goals), goals
    sampling = json.loads((demos / "index.json").read_text())["recipe"]["sampling"]
    assert sampling["focus_fraction"] == 1.0 and sampling["focus_goal_x"] == [0.25, 0.32]
    result, output = invoke("demos", "--focus-view", "top", "--out", str(tmp_path / "never"))
    assert result.exit_code == 2 and "need --focus-fraction" in output and not (tmp_path / "never").exists()


def test_train_sac_runs_a_few_hundred_steps(tmp_path):
    out = tmp_path / "sac_seed5"
    result, output = invoke("train", "sac", "--seed", "5", "--steps", "300", "--eval-every", "150",
                            "--eval-episodes", "1", "--buffer-size", "1000", "--out", str(out))
    assert result.exit_code == 0, output
    assert (out / "policy.zip").exists() and str(out / "policy.zip") in output
    config = json.loads((out / "config.json").read_text())
    assert config["seed"] == 5 and config["steps"] == 300 and config["buffer_size"] == 1000
    assert config["env"]["version"] == "v1"  # the default env: the real arm's limits
    assert config["learning_rate"] == 3e-3  # left out: SACConfig's default, not a copy of it
    curve = (out / "curve.csv").read_text().splitlines()
    assert [line.split(",")[0] for line in curve[1:]] == ["150", "300"]
    from planners.sac import SACPlanner
    from robot.scenario import Scenario

    trajectory = SACPlanner(policy_path=out / "policy.zip").plan(Scenario.on_the_way("side"))
    assert len(trajectory) == 101  # the trained file rolls out a whole 4 s episode


def test_train_sac_rejects_bad_options(tmp_path):
    result, output = invoke("train", "sac", "--env-version", "v7", "--out", str(tmp_path))
    assert result.exit_code == 2 and "v0, v1 or v2" in output
    assert not (tmp_path / "policy.zip").exists()


def test_evaluate_writes_csv_and_table(tmp_path):
    out = tmp_path / "eval.csv"
    result, output = invoke("evaluate", "--episodes", "1", "-p", "straight", "-p", "sac", "--out", str(out))
    assert result.exit_code == 0, output
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 2 * 2  # 2 planners x 2 viewpoints x 1 episode
    for row in rows:
        assert row["within_limits"] == "True", row  # every planner's trajectory, SAC's retimed
        assert float(row["peak_joint_speed"]) <= np.pi and float(row["peak_tool_speed"]) <= 1.0
        assert 0.0 <= float(row["legibility_equal"]) <= 1.0 and 0.0 <= float(row["legibility_to_goal_equal"]) <= 1.0
        assert float(row["equal_time_scale"]) >= 1.0  # 1: the common law; above: slowed for the limits
    assert "slowed" in output
    sac = [r for r in rows if r["planner"] == "sac"]
    # the v1 policy's own motion is within the speed limits too (retimed at most for acceleration)
    assert all(float(r["native_peak_tool_speed"]) <= 1.0 + 1e-6 for r in sac)
    summary = list(csv.DictReader((tmp_path / "eval_summary.csv").open()))
    assert {s["planner"] for s in summary} == {"straight", "sac"}
    assert {"legibility_equal", "peak_tool_speed", "within_limits_rate", "retimed_rate"} <= set(summary[0])
    assert "legib. eq." in output and "max tip m/s" in output and "retimed" in output


def test_evaluate_a_policy_seed_and_the_hard_scene(tmp_path):
    """--policy-seed loads the SAC planners from seed N of their runs (a seed that has no policy yet
    is skipped, saying why); --hard-scene writes the on-the-way scene's table beside the summary."""
    out = tmp_path / "eval.csv"
    result, output = invoke("evaluate", "--episodes", "1", "-p", "straight", "-p", "sac", "--policy-seed", "7",
                            "--hard-scene", "--hard-scene-offset", "0.02", "--out", str(out))
    assert result.exit_code == 0, output
    assert "skipping sac" in output and "seed7" in output and "has not finished" in output
    hard = list(csv.DictReader((tmp_path / "eval_hard_scene.csv").open()))
    assert [(r["planner"], r["viewpoint"], r["distraction_offset"]) for r in hard] == [
        ("straight", "side", "0.0"), ("straight", "side", "0.02"), ("straight", "top", "0.0"), ("straight", "top", "0.02")]
    assert float(hard[0]["rise_over_straight"]) == 0.0 and hard[0]["meets_target"] == "False"
    assert "hard scene" in output
    for wrong, why in ((["--hard-scene-offset", "0.02"], "needs --hard-scene"),
                       (["--hard-scene", "--hard-scene-offset", "0.5"], "at most 0.1 m")):
        result, output = invoke("evaluate", "--episodes", "1", "-p", "straight", *wrong, "--out", str(out))
        assert result.exit_code == 2 and why in output, output
    result, output = invoke("evaluate", "--episodes", "1", "-p", "sac-arc-w300-demos", "--policy-seed", "7",
                            "--out", str(tmp_path / "w300.csv"))
    # a run trained into its own --out folder resumes there, on seed 7's folder, not seed 0's
    assert "--seed 7" in output and "--out data/sac-legible-arc-w300-demos/seed7" in output.replace("\n", "")


def test_evaluate_a_policy_file(tmp_path):
    """--policy loads the SAC planners (and RL-Mix) from one file: the shipped seed 1 policy
    given as a file moves exactly as --policy-seed 1 has it move; a file that is not there, or
    both options at once, is a usage error."""
    from planners.sac import DEFAULT_POLICY

    seed1 = DEFAULT_POLICY.parent.parent / "seed1" / "policy.zip"
    by_file, by_seed = tmp_path / "file.csv", tmp_path / "seed.csv"
    result, output = invoke("evaluate", "--episodes", "1", "-p", "sac", "-p", "rlmix", "--viewpoint", "top",
                            "--policy", str(seed1), "--out", str(by_file))
    assert result.exit_code == 0, output
    result, output = invoke("evaluate", "--episodes", "1", "-p", "sac", "-p", "rlmix", "--viewpoint", "top",
                            "--policy-seed", "1", "--out", str(by_seed))
    assert result.exit_code == 0, output

    def moves(path):
        return [(r["planner"], r["path_length"], r["final_distance"]) for r in csv.DictReader(path.open())]

    assert len(moves(by_file)) == 2 and moves(by_file) == moves(by_seed)
    # each row names the policy it ran, so the seeds of one planner name stay apart in the CSVs
    for path in (by_file, by_seed):
        assert {r["policy"] for r in csv.DictReader(path.open())} == {"data/sac-v1/seed1/policy.zip"}
    result, output = invoke("evaluate", "--episodes", "1", "-p", "sac", "--policy", str(tmp_path / "none.zip"))
    assert result.exit_code == 2 and "none.zip" in output
    result, output = invoke("evaluate", "--episodes", "1", "-p", "sac", "--policy", str(seed1), "--policy-seed", "1")
    assert result.exit_code == 2 and "not both" in output


def test_evaluate_command_stands_alone(tmp_path):
    """Each command is a module-level function: it runs in an app of its own."""
    import typer

    from app.cli_evaluate import evaluate_command

    alone = typer.Typer()
    alone.command()(evaluate_command)
    out = tmp_path / "alone.csv"
    result = runner.invoke(alone, ["--episodes", "1", "-p", "expert", "--viewpoint", "top", "--arrival-time", "3.0",
                                   "--out", str(out)])
    assert result.exit_code == 0, result.output
    (row,) = list(csv.DictReader(out.open()))
    assert row["planner"] == "expert" and row["viewpoint"] == "top" and row["retimed"] in ("True", "False")
    bad = runner.invoke(alone, ["--episodes", "1", "-p", "expert", "--arrival-time", "9", "--out", str(out)])
    assert bad.exit_code == 2 and "equal_arrival_time" in bad.output


def test_planner_choices_come_from_the_registry():
    result, output = invoke("plan", "--planner", "teleport")
    assert result.exit_code != 0
    offered = output.split("choose from")[1]
    assert all(name in offered for name in PLANNER_NAMES)


def test_evaluate_skips_unloadable_planner(monkeypatch, tmp_path):
    from planners import evaluate as ev

    def factory(name):
        if name == "bc":
            raise FileNotFoundError("no model")
        from planners.base import make_planner
        return make_planner(name)

    loaded, skipped = ev.load_planners(["straight", "bc"], factory)
    assert list(loaded) == ["straight"] and "no model" in skipped["bc"]
    result = ev.evaluate(ev.EvaluationConfig(episodes=1, viewpoints=("side",)), loaded, progress=False)
    row = result.rows[0]
    assert row["planner"] == "straight" and row["seed"] == 10_000
    assert 0.0 <= row["legibility"] <= 1.0 and np.isfinite(row["path_length"])


def test_legibility_until_arrival_ignores_the_wait_at_the_goal():
    """A reach that arrives early and then waits scores higher over the whole episode than over
    its motion: the full-episode legibility rewards speed, the arrival-truncated one does not."""
    from planners import evaluate as ev
    from planners.straight import StraightPlanner
    from robot.scenario import Scenario

    scenario = Scenario.on_the_way("side")
    reach = StraightPlanner().plan(scenario)
    metrics = ev.episode_metrics(reach, scenario.viewpoint)
    arrival = int(np.flatnonzero(np.linalg.norm(reach.tip_positions - scenario.goal, axis=1) <= 0.02)[0])
    waits = 40
    def held(values):
        return np.concatenate([values[: arrival + 1], np.repeat(values[arrival:arrival + 1], waits, 0)])

    padded = Trajectory(np.concatenate([reach.times[: arrival + 1], reach.times[arrival] + 0.04 * np.arange(1, waits + 1)]),
                        held(reach.joints), held(reach.tip_positions), held(reach.tip_orientations),
                        scenario, "padded", True, {})
    padded_metrics = ev.episode_metrics(padded, scenario.viewpoint)
    assert padded_metrics["legibility"] > metrics["legibility_to_goal"] + 0.05
    assert padded_metrics["legibility_to_goal"] == pytest.approx(metrics["legibility_to_goal"])
    never = ev.legibility_until_arrival(reach, scenario.viewpoint, None)
    assert np.isnan(never)


def test_evaluate_accepts_continuous_viewpoints_and_skips_rlmix_there(tmp_path):
    from planners import evaluate as ev
    from planners.sac import RLMixPlanner
    from planners.straight import StraightPlanner
    from robot.viewpoint import Viewpoint

    class TinyRLMix(StraightPlanner):  # RL-Mix's viewpoint rule without loading a policy
        supports = staticmethod(RLMixPlanner.supports)

    config = ev.EvaluationConfig(episodes=1, viewpoints=("side", "-45,30"))
    result = ev.evaluate(config, {"straight": StraightPlanner(), "rlmix": TinyRLMix()}, progress=False)
    views = {(r["planner"], r["viewpoint"]) for r in result.rows}
    custom = Viewpoint.parse("-45,30").label
    assert views == {("straight", "side"), ("straight", custom), ("rlmix", "side")}
    assert "not defined" in result.skipped["rlmix"]
    bad = CliRunner().invoke(app, ["evaluate", "--episodes", "1", "--viewpoint", "sideways", "-o", str(tmp_path / "e.csv")])
    assert bad.exit_code == 2 and "sideways" in bad.output


def test_train_sac_refuses_a_folder_whose_run_learned_on_another_reward(tmp_path):
    """Two weights of one reward term share a default folder: a second weight must not resume
    or overwrite the first's run (the weight-300 progress run needs its own --out)."""
    from dataclasses import asdict

    from robot.env import EnvConfig
    from robot.files import jsonable
    from robot.reward import RewardConfig

    run = tmp_path / "seed0"
    run.mkdir()
    recorded = EnvConfig(reward=RewardConfig(legibility_progress_weight=100.0))
    (run / "config.json").write_text(json.dumps({"seed": 0, "env": jsonable(asdict(recorded))}))
    for extra in (["--resume"], []):
        result, output = invoke("train", "sac", "--legibility-progress-weight", "300", "--steps", "10",
                                "--out", str(run), *extra)
        assert result.exit_code == 1, output
        assert "reward.legibility_progress_weight" in output and "another --out" in output
    assert sorted(p.name for p in run.iterdir()) == ["config.json"]


def test_the_folder_check_reads_configs_as_config_json_rounds_them():
    """Older runs wrote pi as 3.14159: the same env, not another one; another weight or other
    dynamics are named by field."""
    from dataclasses import replace

    from planners.sac_runs import differing_fields as _differing_fields
    from robot.env import EnvConfig
    from robot.reward import RewardConfig

    assert _differing_fields(replace(EnvConfig.v0(), max_joint_speed=3.14159), EnvConfig.v0()) == []
    assert _differing_fields(EnvConfig(), EnvConfig.v0()) == ["limits", "version"]
    assert _differing_fields(EnvConfig(reward=RewardConfig(legibility_weight=4.0)), EnvConfig()) == \
        ["reward.legibility_weight"]
    assert _differing_fields(EnvConfig(start_qpos=(0.0,) * 6), EnvConfig()) == ["start_qpos"]
    end_rule = RewardConfig(legibility_progress_weight=100.0, legibility_progress_rule="end")
    assert _differing_fields(EnvConfig(reward=end_rule), EnvConfig(reward=replace(end_rule, legibility_progress_rule="score"))) \
        == ["reward.legibility_progress_rule"]


def test_train_sac_takes_the_progress_rule_only_with_the_progress_term(tmp_path):
    """--legibility-progress-rule without the term's weight would be silently ignored: refused
    (exit 2, nothing written); an unknown rule is refused naming the rules."""
    out = tmp_path / "seed0"
    result, output = invoke("train", "sac", "--legibility-progress-rule", "end", "--steps", "10", "--out", str(out))
    assert result.exit_code == 2 and "needs --legibility-progress-weight" in output, output
    result, output = invoke("train", "sac", "--legibility-progress-weight", "100", "--legibility-progress-rule",
                            "middle", "--steps", "10", "--out", str(out))
    assert result.exit_code == 2 and "score, trapezoid, end" in output, output
    assert not out.exists()


def test_train_curves_names_each_runs_best_evaluation(tmp_path):
    from planners.sac import BEST_RECORD, SACConfig, train_sac

    config = SACConfig(learning_starts=50, eval_every=50, eval_episodes=2, checkpoint_every=100,
                       batch_size=32, buffer_size=10_000, net_arch=(32, 32))
    train_sac(seed=0, steps=150, out_dir=tmp_path / "seed0", config=config, progress_bar=False)
    best = json.loads((tmp_path / "seed0" / BEST_RECORD).read_text())
    result, output = invoke("train", "curves", "--root", str(tmp_path))
    assert result.exit_code == 0, output
    assert f"best evaluation: {int(best['timesteps'])} steps, success {best['success_rate']:.0%}" in output
    assert "seed0/best_policy.zip" in output
