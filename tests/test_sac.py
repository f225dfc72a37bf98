"""SAC end to end on the real environment: a few hundred steps of training, a checkpoint, a
resume, the learning curve, and the SAC and RL-Mix planners on the result."""

import csv

import numpy as np
import pytest

from planners.replay_store import load_replay_buffer
from planners.sac import (
    CURVE_COLUMNS,
    RLMixPlanner,
    SACConfig,
    SACPlanner,
    load_policy,
    policy_env_config,
    tell_viewpoint,
    train_sac,
)
from robot.env import EnvConfig, LegibleReachEnv
from robot.scenario import Scenario
from robot.viewpoint import Viewpoint

TINY = SACConfig(learning_starts=100, eval_every=150, eval_episodes=2, checkpoint_every=150,
                 batch_size=32, buffer_size=10_000, net_arch=(32, 32))


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("sac") / "seed0"
    policy = train_sac(seed=0, steps=300, out_dir=out, config=TINY, progress_bar=False)
    return out, policy


def test_training_writes_policy_checkpoint_and_curve(trained):
    out, policy = trained
    assert policy.exists() and (out / "checkpoint.zip").exists() and (out / "config.json").exists()
    rows = list(csv.DictReader((out / "curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [150, 300]
    assert float(rows[0]["wall_minutes"]) <= float(rows[1]["wall_minutes"])
    for row in rows:  # within 2 cm is within 10 cm
        assert float(row["success_rate"]) <= float(row["success_rate_10cm"])


class ZeroTorque:
    """A scripted policy with SB3's predict signature: no torque, so the arm holds its start
    pose (gravity compensation) and the outcome of every episode is known in advance."""

    def predict(self, observation, deterministic=True):
        return np.zeros(6, dtype=np.float32), None


def test_evaluation_counts_success_at_2cm_and_10cm_per_viewpoint():
    """Scenes whose goal lies 5 cm below the held tool tip: never within 2 cm, always within
    10 cm, final distance 5 cm; at the tip itself: success everywhere and a return near 0
    (Eq. 1: no distance, no rotation, above the table, far from the distraction)."""
    from planners.sac import evaluate_policy_success
    from robot.scenario import ScenarioSampling

    env = LegibleReachEnv()
    env.reset(seed=0)
    tip = env.tool_tip()[0]
    below = (tip[0], 0.0, tip[2] - 0.05)

    def scenes(goal):
        return LegibleReachEnv(sampling=ScenarioSampling(goal_nominal=goal, half_range=0.0,
                                                         distraction_nominal=(0.6, -0.15, 0.01)))

    near = evaluate_policy_success(ZeroTorque(), scenes(below), episodes=8)
    assert near["success_rate"] == 0.0 and near["success_rate_10cm"] == 1.0
    assert near["median_final_distance"] == pytest.approx(0.05, abs=1e-4)
    assert near["success_rate_side"] == near["success_rate_top"] == 0.0
    at_tip = evaluate_policy_success(ZeroTorque(), scenes(tuple(tip)), episodes=8)
    assert at_tip["success_rate"] == at_tip["success_rate_side"] == at_tip["success_rate_top"] == 1.0
    assert at_tip["mean_return"] == pytest.approx(0.0, abs=0.05)


def test_resume_continues_to_the_requested_total(trained):
    out, _ = trained
    train_sac(seed=0, steps=450, out_dir=out, resume=True, config=TINY, progress_bar=False)
    rows = list(csv.DictReader((out / "curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [150, 300, 450]
    assert load_policy(out / "policy.zip").num_timesteps == 450


def test_resume_without_its_replay_buffer_refills_one_with_the_policy_first(tmp_path):
    """A checkpoint shipped without its (large) replay buffer: the resumed run first collects
    ``resume_refill`` steps with the trained policy's own actions (counted as training steps),
    then updates; its SB3 log goes beside the first one's."""
    from dataclasses import replace

    from stable_baselines3 import SAC

    config = replace(TINY, resume_refill=60)
    out = tmp_path / "seed0"
    train_sac(seed=0, steps=150, out_dir=out, config=config, progress_bar=False)
    first_log = (out / "sb3_log" / "progress.csv").read_text()
    (out / "replay_buffer.npz").unlink()
    train_sac(seed=0, steps=300, out_dir=out, resume=True, config=config, progress_bar=False)
    resumed = SAC.load(out / "checkpoint.zip", device="cpu")
    load_replay_buffer(resumed.replay_buffer, out / "replay_buffer.npz")
    assert resumed.num_timesteps == 300
    assert resumed.replay_buffer.size() == 300 - 150  # 60 refilled + 90 trained, none lost or doubled
    assert (out / "sb3_log" / "progress.csv").read_text() == first_log
    assert (out / "sb3_log" / "from-210" / "progress.csv").exists()


def test_the_refill_is_the_trained_policys_own_motion(tmp_path):
    """On the shipped policy's checkpoint: the refilled actions follow the trained actor (its mean
    action at each stored observation), not a warm-up's uniform noise on [-1, 1]."""
    import shutil

    from stable_baselines3 import SAC

    from planners.sac import DEFAULT_POLICY
    from planners.sac_checkpoint import refill_replay_buffer

    shutil.copy(DEFAULT_POLICY.parent / "checkpoint.zip", tmp_path / "checkpoint.zip")
    model = SAC.load(tmp_path / "checkpoint.zip", env=LegibleReachEnv(policy_env_config(DEFAULT_POLICY)),
                     device="cpu", buffer_size=1_000)
    steps_before = model.num_timesteps
    refill_replay_buffer(model, 100)
    assert model.num_timesteps == steps_before + 100 and model.replay_buffer.size() == 100
    observations = model.replay_buffer.observations[:100, 0]
    stored = model.replay_buffer.actions[:100, 0]
    mean_action = model.policy.scale_action(model.predict(observations, deterministic=True)[0])
    assert np.abs(stored - mean_action).mean() < 0.25  # uniform noise would be about 0.7 away


def test_resume_without_checkpoint_says_so(tmp_path):
    with pytest.raises(FileNotFoundError, match="without --resume"):
        train_sac(seed=1, steps=10, out_dir=tmp_path / "none", resume=True, config=TINY, progress_bar=False)


def recording(planner):
    """Keep every observation the planner's policy is given (the real model still acts)."""
    seen = []
    predict = planner.model.predict

    def predict_and_record(observation, deterministic=True):
        seen.append(np.array(observation))
        return predict(observation, deterministic=deterministic)

    planner.model.predict = predict_and_record
    return seen


def test_rlmix_is_the_sac_policy_told_the_other_viewpoint(trained):
    """The dynamics do not depend on the viewpoint, only the policy's observation does: so
    RL-Mix's motion on a side-view scene is exactly SAC's motion on the same scene seen from the
    top, and differs from SAC's own side-view motion; the trajectory keeps the true viewpoint
    (it is filmed and judged from there)."""
    _, policy = trained
    side = Scenario.on_the_way("side")
    sac_planner, mix_planner = SACPlanner(policy_path=policy), RLMixPlanner(policy_path=policy)
    sac_seen, mix_seen = recording(sac_planner), recording(mix_planner)
    sac = sac_planner.plan(side)
    mix = mix_planner.plan(side)
    sac_top = SACPlanner(policy_path=policy).plan(side.with_viewpoint(Viewpoint.preset("top")))
    assert len(sac) == len(mix) == len(sac_top) == 101
    np.testing.assert_allclose(mix.joints, sac_top.joints, atol=1e-5)
    assert np.abs(mix.joints - sac.joints).max() > 1e-3
    assert sac.metadata["told_viewpoint"] == "side" and mix.metadata["told_viewpoint"] == "top"
    assert sac.scenario.viewpoint == mix.scenario.viewpoint == Viewpoint.preset("side")
    # What each policy was given, step by step: the state of its own rollout, with the view-
    # dependent entries computed for the told viewpoint.
    for seen, trajectory, told in ((sac_seen, sac, "side"), (mix_seen, mix, "top")):
        view = Viewpoint.preset(told)
        assert len(seen) == 100
        for obs, tip in zip(seen, trajectory.tip_positions[:-1], strict=True):
            np.testing.assert_allclose(obs[12:15], tip, atol=1e-6)
            np.testing.assert_allclose(obs[31:33], view.project(np.array(side.distraction)) - view.project(tip),
                                       atol=1e-5)
            np.testing.assert_allclose(obs[33:36], view.encoding(), atol=1e-7)


def test_told_viewpoint_rewrites_only_the_view_dependent_observation():
    env = LegibleReachEnv()
    obs, _ = env.reset(options={"scenario": Scenario.on_the_way("side")})
    told = tell_viewpoint(obs, Viewpoint.preset("top"))
    np.testing.assert_array_equal(told[:31], obs[:31])
    np.testing.assert_allclose(told[33:36], [0, 0, -1], atol=1e-6)
    env.reset(options={"scenario": Scenario.on_the_way("top")})
    np.testing.assert_allclose(told[31:], env._observe()[0][31:], atol=1e-6)


def test_planner_runs_the_policy_on_the_dynamics_it_was_trained_in(trained, tmp_path):
    import json
    import shutil

    from planners.sac import policy_env_config

    out, policy = trained
    current = policy_env_config(policy)
    assert current.version == "v1" and current.limits == EnvConfig().limits
    assert current.max_joint_speed == pytest.approx(np.pi)
    old = tmp_path / "old"
    old.mkdir()
    shutil.copy(policy, old / "policy.zip")
    config = json.loads((out / "config.json").read_text())
    for key in ("version", "limits", "limit_margin"):  # written before v1 existed
        del config["env"][key]
    (old / "config.json").write_text(json.dumps(config))
    before_v1 = SACPlanner(policy_path=old / "policy.zip").env.config
    assert before_v1.version == "v0" and before_v1.limits is None
    assert before_v1.max_joint_speed == pytest.approx(np.pi)
    del config["env"]["max_joint_speed"]  # written before the motor model existed
    config["env"]["torque_scale"] = 0.5
    (old / "config.json").write_text(json.dumps(config))
    planner = SACPlanner(policy_path=old / "policy.zip")
    assert planner.env.config.max_joint_speed is None and planner.env.config.torque_scale == 0.5
    assert planner.env.config.limits is None
    (old / "config.json").write_text("{not json")
    with pytest.raises(ValueError, match="config.json"):
        policy_env_config(old / "policy.zip")


def test_missing_or_corrupt_policy_is_explained(tmp_path):
    with pytest.raises(FileNotFoundError, match="legible train sac"):
        load_policy(tmp_path / "absent.zip")
    (tmp_path / "bad.zip").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="corrupt"):
        load_policy(tmp_path / "bad.zip")


def test_learning_curve_plot(trained, tmp_path):
    from planners.curves import plot_learning_curves

    out, _ = trained
    png = plot_learning_curves(out.parent, tmp_path / "curves.png")
    assert png.stat().st_size > 1000
    rows = list(csv.DictReader(png.with_suffix(".csv").open()))
    assert rows[0]["seeds"] == "1"


def test_learning_curves_are_titled_with_the_env_and_the_reward_the_runs_trained_on(trained, tmp_path):
    """Fig. 5's title names the env and the reward terms (with the progress term's rule), so
    curves of sac-legible or sac-score cannot pass for the paper's Eq. 1 runs."""
    import json
    import shutil

    from planners.curves import learning_curves_title, load_curves

    def title(root):
        return " ".join(learning_curves_title(root, load_curves(root)).split())  # as one line

    out, _ = trained
    assert "SAC on LegibleReach-v1 (Eq. 1), mean ± SD over 1 seed(s)" == title(out.parent)
    scored = tmp_path / "score" / "seed0"
    scored.mkdir(parents=True)
    shutil.copy(out / "curve.csv", scored / "curve.csv")
    config = json.loads((out / "config.json").read_text())
    config["env"]["reward"].update(legibility_progress_weight=150.0, legibility_progress_rule="score")
    (scored / "config.json").write_text(json.dumps(config))
    assert "(Eq. 1 + progress legibility term 150 (score rule))" in title(scored.parent)
    config.update(gamma=0.99, demonstrations="data/demos-views")
    config["env"]["reward"].update(goal_distance_cap=0.02, shaping_discount=0.99)
    (scored / "config.json").write_text(json.dumps(config))
    assert ("(Eq. 1 + progress legibility term 150 (score rule), goal term capped at 2 cm and shaped, gamma 0.99, "
            "with demonstrations (demos-views))") in title(scored.parent)
    old = tmp_path / "seed0"  # a run from before v1: its config.json names no version
    old.mkdir()
    shutil.copy(out / "curve.csv", old / "curve.csv")
    config = json.loads((out / "config.json").read_text())
    del config["env"]["version"]
    (old / "config.json").write_text(json.dumps(config))
    assert title(tmp_path).startswith("SAC on LegibleReach-v0 (Eq. 1),")
    # A run begun from another's checkpoint: its curve up to there is the source's.
    config = json.loads((scored / "config.json").read_text())
    config["started_from"] = {"folder": "data/sac-legible-arc/seed0", "timesteps": 150000}
    (scored / "config.json").write_text(json.dumps(config))
    assert title(scored.parent).endswith("; continued at 150K from data/sac-legible-arc (the curve before is that "
                                         "run's)")


def test_the_title_says_fewer_seeds_only_where_one_stopped_early_and_fits_the_figure(tmp_path):
    """A resume's refill moves a run's evaluations onto other steps (a gap inside the run): that
    is not a seed that stopped early. One that did is named with the last step all seeds reach.
    Every line fits the figure (a long reward description was clipped at both ends)."""
    from planners.curves import learning_curves_title, load_curves

    def write(run, steps):
        (tmp_path / run).mkdir()
        with (tmp_path / run / "curve.csv").open("w") as f:
            f.write(",".join(CURVE_COLUMNS) + "\n")
            for step in steps:
                f.write(",".join([str(step)] + ["1.0"] * (len(CURVE_COLUMNS) - 1)) + "\n")

    write("seed0", range(5000, 200001, 5000))
    write("seed1", [*range(5000, 160000, 5000), *range(165000, 200001, 5000)])  # resumed at 150K
    title = learning_curves_title(tmp_path, load_curves(tmp_path))
    assert "fewer beyond" not in title and "2 seed(s)" in title
    write("seed2", range(5000, 150001, 5000))  # stopped at 150K
    title = learning_curves_title(tmp_path, load_curves(tmp_path), width=40)
    assert "up to 150K steps, fewer beyond" in " ".join(title.split())
    assert max(len(line) for line in title.splitlines()) <= 40


def test_steps_to_target_is_the_first_evaluation_that_stays_above_it():
    from planners.curves import steps_to_target

    rows = [{"timesteps": t, "wall_minutes": t / 1000, "success_rate": s}
            for t, s in ((5000, 0.5), (10000, 0.95), (15000, 0.9), (20000, 0.95), (25000, 1.0))]
    assert steps_to_target(rows) == (20000, 20.0)
    assert steps_to_target(rows[:3]) is None


def summary_by_view(planner: str, episodes: int) -> dict[str, dict]:
    from planners.evaluate import EvaluationConfig, evaluate

    result = evaluate(EvaluationConfig(episodes=episodes, planners=(planner,)), progress=False)
    assert not result.skipped, result.skipped
    return {row["viewpoint"]: row for row in result.summary}


@pytest.mark.slow
def test_the_shipped_policy_reaches_the_goal_as_the_readme_states():
    """README, evaluation: on 100 held-out scenes per viewpoint the shipped `sac` policy
    (data/sac-v1/seed0/policy.zip: Eq. 1 on LegibleReach-v1, run on the env its config.json
    names; seed 0 at 200K steps) reaches the goal within 2 cm in 98% of episodes from the side and
    100% from the top (the learned-planners target: at least 95%), in about 0.6 s, its own motion
    within 180 deg/s at every joint and 1 m/s at the tool."""
    summary = summary_by_view("sac", episodes=100)
    for view in ("side", "top"):
        assert summary[view]["episodes"] == 100
        assert summary[view]["success_rate"] >= 0.95, (view, summary[view])
        assert summary[view]["time_to_goal"] < 0.7
        assert summary[view]["native_peak_joint_speed"] <= 3.1416 and summary[view]["native_peak_tool_speed"] <= 1.0


def test_each_kind_of_run_has_a_folder_of_its_own():
    """Runs of different kinds (which reward terms, which dynamics, which viewpoint sampling)
    never resume each other's checkpoints: the default folder follows the kind. (Two weights of
    the same term share a kind: a second weight needs --out, as the README's weight-300 run.)"""
    from planners.sac import DATA, default_run_dir
    from robot.reward import RewardConfig
    from robot.scenario import ScenarioSampling
    from robot.viewpoint import ViewpointRange

    configs = {"sac-v1": EnvConfig(), "sac": EnvConfig.v0(),
               "sac-legible": EnvConfig(reward=RewardConfig(legibility_weight=4.0)),
               "sac-legible-progress": EnvConfig(reward=RewardConfig(legibility_progress_weight=100.0,
                                                                     legibility_progress_rule="end")),
               "sac-legible-trapezoid": EnvConfig(reward=RewardConfig(legibility_progress_weight=100.0,
                                                                      legibility_progress_rule="trapezoid")),
               "sac-legible-score": EnvConfig(reward=RewardConfig(legibility_progress_weight=150.0)),
               "sac-continuous": EnvConfig(sampling=ScenarioSampling(viewpoint_range=ViewpointRange())),
               "sac-continuous-score": EnvConfig(sampling=ScenarioSampling(viewpoint_range=ViewpointRange()),
                                                 reward=RewardConfig(legibility_progress_weight=150.0))}
    for folder, config in configs.items():
        assert default_run_dir(config, 2) == DATA / folder / "seed2"
    # A combination without a folder of its own is refused by name rather than sharing another's.
    from planners.sac import RunFolderError

    unnamed = EnvConfig(sampling=ScenarioSampling(viewpoint_range=ViewpointRange()),
                        reward=RewardConfig(legibility_weight=4.0))
    with pytest.raises(RunFolderError, match="no default folder.*--out"):
        default_run_dir(unnamed, 0)


def test_train_sac_itself_refuses_a_folder_whose_run_learned_on_another_env(tmp_path):
    """The check sits in train_sac, so every caller (the CLI, ``legible reproduce --retrain``, a
    script) is stopped before it writes: another weight, or the first progress rule's run resumed
    under the default rule, is named by field; the same env resumes."""
    import json
    from dataclasses import replace

    from planners.sac import RunFolderError
    from robot.reward import RewardConfig

    end_rule = replace(TINY, env=EnvConfig(reward=RewardConfig(legibility_progress_weight=100.0,
                                                               legibility_progress_rule="end")))
    run = tmp_path / "seed0"
    train_sac(seed=0, steps=150, out_dir=run, config=end_rule, progress_bar=False)
    recorded = json.loads((run / "config.json").read_text())
    del recorded["env"]["reward"]["legibility_progress_rule"]  # as session 6's runs wrote it
    (run / "config.json").write_text(json.dumps(recorded))
    before = {p.name: p.stat().st_mtime_ns for p in run.iterdir()}
    for other, field_name in ((RewardConfig(legibility_progress_weight=100.0), "legibility_progress_rule"),
                              (RewardConfig(legibility_progress_weight=300.0, legibility_progress_rule="end"),
                               "legibility_progress_weight")):
        for resume in (True, False):
            with pytest.raises(RunFolderError, match=f"reward.{field_name}"):
                train_sac(seed=0, steps=300, out_dir=run, resume=resume, config=replace(end_rule, env=EnvConfig(reward=other)),
                          progress_bar=False)
    assert {p.name: p.stat().st_mtime_ns for p in run.iterdir()} == before
    train_sac(seed=0, steps=300, out_dir=run, resume=True, config=end_rule, progress_bar=False)


def test_a_progress_reward_run_records_its_reward_and_its_planner_runs_on_it(tmp_path):
    """The progress legibility term trains end to end and the run's config.json names its
    weight and rule; the planners of both rules roll the policy out on the run's dynamics (the
    reward plays no part in a rollout)."""
    import json
    from dataclasses import replace

    from planners.sac_variants import SACArcPlanner, SACLegibleProgressPlanner, SACScorePlanner
    from robot.reward import RewardConfig

    config = replace(TINY, env=EnvConfig(reward=RewardConfig(legibility_progress_weight=100.0)))
    policy = train_sac(seed=0, steps=150, out_dir=tmp_path / "seed0", config=config, progress_bar=False)
    recorded = json.loads((tmp_path / "seed0" / "config.json").read_text())["env"]["reward"]
    assert recorded["legibility_progress_weight"] == 100.0 and recorded["legibility_weight"] == 0.0
    assert recorded["legibility_progress_rule"] == "score"
    rows = list(csv.DictReader((tmp_path / "seed0" / "curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [150]
    for planner_class, name in ((SACLegibleProgressPlanner, "sac-progress"), (SACScorePlanner, "sac-score"),
                                (SACArcPlanner, "sac-arc")):
        planner = planner_class(policy)
        assert planner.env.config == replace(EnvConfig(), reward=planner.env.config.reward)
        trajectory = planner.plan(Scenario.on_the_way("side"))
        assert trajectory.planner == name and len(trajectory) > 1


def test_a_run_resumes_only_with_the_learner_settings_and_demonstrations_it_started_with(tmp_path):
    """SAC.load keeps a run's saved discount and the demonstrations are shown again from the
    library the new config names: resuming a run with others is refused, naming them; a run
    recorded before demonstrations existed had none, and a library path with a trailing slash is
    the same library."""
    import json
    from dataclasses import asdict, replace

    from planners.sac_runs import TRAINING_KEYS, RunFolderError, check_run_folder
    from robot.files import jsonable

    def settings(config):
        return {key: getattr(config, key) for key in TRAINING_KEYS}

    with_demos = replace(TINY, demonstrations="data/demos-views")
    run = tmp_path / "seed0"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"seed": 0, **jsonable(asdict(with_demos))}))
    check_run_folder(with_demos.env, run, True, settings(replace(with_demos, demonstrations="data/demos-views/")))
    for other, key in ((replace(with_demos, demonstrations=None), "demonstrations"),
                       (replace(with_demos, demo_fraction=0.25), "demo_fraction"),
                       (replace(with_demos, gamma=0.99), "gamma"),
                       (replace(with_demos, buffer_size=with_demos.buffer_size // 2), "buffer_size")):
        for resume in (True, False):
            with pytest.raises(RunFolderError, match=f"other settings \\({key} differ"):
                check_run_folder(other.env, run, resume, settings(other))
    recorded = {"seed": 0, **jsonable(asdict(TINY))}
    for key in ("demonstrations", "demo_fraction", "demo_viewpoints"):
        del recorded[key]  # as runs before session 10 wrote it
    (run / "config.json").write_text(json.dumps(recorded))
    check_run_folder(TINY.env, run, True, settings(TINY))
    with pytest.raises(RunFolderError, match="demonstrations"):
        check_run_folder(TINY.env, run, True, settings(with_demos))


def test_the_run_keeps_its_best_evaluation_and_a_resume_goes_on_ranking_against_it(tmp_path):
    """``best_policy.zip`` is the policy at the curve's best row (success at 2 cm, then return),
    ``best.json`` that row; a resume ranks its new evaluations against it; a fresh start in the
    folder forgets it; a best kept after the checkpoint a resume goes on from is dropped."""
    import json

    from planners.sac import BEST_POLICY, BEST_RECORD, selection_key

    config = SACConfig(learning_starts=50, eval_every=50, eval_episodes=2, checkpoint_every=100,
                       batch_size=32, buffer_size=10_000, net_arch=(32, 32))
    out = tmp_path / "seed0"
    train_sac(seed=0, steps=200, out_dir=out, config=config, progress_bar=False)
    rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader((out / "curve.csv").open())]
    best = json.loads((out / BEST_RECORD).read_text())
    top = max(rows, key=selection_key)  # max() keeps the first of equals, as the run does
    assert best["timesteps"] == top["timesteps"]
    assert best["mean_return"] == pytest.approx(top["mean_return"])
    assert load_policy(out / BEST_POLICY).num_timesteps == top["timesteps"]

    # A resume from the 200-step checkpoint: its evaluations compete with the recorded best.
    train_sac(seed=0, steps=300, out_dir=out, resume=True, config=config, progress_bar=False)
    rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader((out / "curve.csv").open())]
    assert [r["timesteps"] for r in rows] == [50, 100, 150, 200, 250, 300]
    top = max(rows, key=selection_key)
    assert json.loads((out / BEST_RECORD).read_text())["timesteps"] == top["timesteps"]
    assert load_policy(out / BEST_POLICY).num_timesteps == top["timesteps"]

    # A best from beyond the checkpoint (the run went on and was stopped before saving again).
    (out / BEST_RECORD).write_text(json.dumps({**top, "timesteps": 10_000, "success_rate": 2.0}))
    train_sac(seed=0, steps=350, out_dir=out, resume=True, config=config, progress_bar=False)
    assert json.loads((out / BEST_RECORD).read_text())["timesteps"] == 350  # the only row ranked since

    train_sac(seed=0, steps=50, out_dir=out, config=config, progress_bar=False)
    assert json.loads((out / BEST_RECORD).read_text())["timesteps"] == 50
