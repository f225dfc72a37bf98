"""SAC end to end on the real environment: a few hundred steps of training, a checkpoint, a
resume, the learning curve, and the SAC and RL-Mix planners on the result."""

import csv

import numpy as np
import pytest

from planners.sac import RLMixPlanner, SACConfig, SACPlanner, load_policy, tell_viewpoint, train_sac
from robot.env import LegibleReachEnv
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
    assert all(0.0 <= float(r["success_rate"]) <= 1.0 for r in rows)


def test_resume_continues_to_the_requested_total(trained):
    out, _ = trained
    train_sac(seed=0, steps=450, out_dir=out, resume=True, config=TINY, progress_bar=False)
    rows = list(csv.DictReader((out / "curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [150, 300, 450]
    assert load_policy(out / "policy.zip").num_timesteps == 450


def test_resume_without_checkpoint_says_so(tmp_path):
    with pytest.raises(FileNotFoundError, match="without --resume"):
        train_sac(seed=1, steps=10, out_dir=tmp_path / "none", resume=True, config=TINY, progress_bar=False)


def test_sac_and_rlmix_planners_roll_out_and_differ_only_in_the_told_viewpoint(trained):
    _, policy = trained
    scenario = Scenario.on_the_way("side")
    sac = SACPlanner(policy_path=policy).plan(scenario)
    mix = RLMixPlanner(policy_path=policy).plan(scenario)
    assert len(sac) == len(mix) == 101
    assert sac.metadata["told_viewpoint"] == "side" and mix.metadata["told_viewpoint"] == "top"
    assert sac.scenario.viewpoint == mix.scenario.viewpoint == Viewpoint.preset("side")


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
    assert policy_env_config(policy).max_joint_speed == pytest.approx(np.pi)
    old = tmp_path / "old"
    old.mkdir()
    shutil.copy(policy, old / "policy.zip")
    config = json.loads((out / "config.json").read_text())
    del config["env"]["max_joint_speed"]  # written before the motor model existed
    config["env"]["torque_scale"] = 0.5
    (old / "config.json").write_text(json.dumps(config))
    planner = SACPlanner(policy_path=old / "policy.zip")
    assert planner.env.config.max_joint_speed is None and planner.env.config.torque_scale == 0.5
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


def test_steps_to_target_is_the_first_evaluation_that_stays_above_it():
    from planners.curves import steps_to_target

    rows = [{"timesteps": t, "wall_minutes": t / 1000, "success_rate": s}
            for t, s in ((5000, 0.5), (10000, 0.95), (15000, 0.9), (20000, 0.95), (25000, 1.0))]
    assert steps_to_target(rows) == (20000, 20.0)
    assert steps_to_target(rows[:3]) is None
