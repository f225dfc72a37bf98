"""``LegibleReach-v2``: v1 with the episode's elapsed share observed (index 36), and the precision
bonus's ``"final"`` rule that needs it: paid over the episode's last second only, so that it pays
for where the tool tip settles and not for arriving early."""

import json
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from typer.testing import CliRunner

from app.cli import app
from planners.reward_relabel import relabel_rewards
from planners.sac import RunFolderError, SACPlanner, default_run_dir, train_sac
from planners.sac_runs import RUN_FOLDERS, START_FROM_REWARD_FIELDS, describe_training, run_kind
from robot.env import OBSERVATION_SIZE, EnvConfig, LegibleReachEnv
from robot.reward import RewardConfig, reward_from_quantities
from robot.scenario import Scenario
from tests.test_goal_precision import PLAIN, PRECISE, _reach_near_the_goal
from tests.test_sac import TINY

PLAIN_V2 = replace(PLAIN, version="v2")
HOLD_V2 = replace(PRECISE, version="v2")
# Paid over the last 10 of the 60 steps: the reach below is within 3 cm from step 40 on.
FINAL_V2 = replace(HOLD_V2, reward=replace(HOLD_V2.reward, goal_precision_rule="final", goal_precision_final_steps=10))


def _observations(config: EnvConfig) -> np.ndarray:
    """The observations of one fixed torque-free episode on ``config``'s env (torque control)."""
    env = LegibleReachEnv(config)
    rng = np.random.default_rng(4)
    observations = [env.reset(options={"scenario": Scenario.on_the_way("top")})[0]]
    for _ in range(config.max_steps):
        observations.append(env.step(rng.uniform(-0.3, 0.3, 6).astype(np.float32))[0])
    return np.array(observations)


def test_of_version_gives_each_versions_own_config():
    """``--env-version`` builds its env through ``EnvConfig.of_version``: v0 without the governor."""
    assert EnvConfig.of_version("v0", max_steps=30) == EnvConfig.v0(max_steps=30)
    assert EnvConfig.of_version("v1", max_steps=30) == EnvConfig(max_steps=30)
    assert EnvConfig.of_version("v2", max_steps=30) == EnvConfig.v2(max_steps=30)
    with pytest.raises(ValueError, match="version must be one of"):
        EnvConfig.of_version("v7")


def test_v2_observes_the_elapsed_share_of_the_episode_and_moves_as_v1():
    v1, v2 = EnvConfig(max_steps=30), EnvConfig.v2(max_steps=30)
    assert (v1.observation_size, v2.observation_size) == (OBSERVATION_SIZE, OBSERVATION_SIZE + 1) == (36, 37)
    before, after = _observations(v1), _observations(v2)
    assert before.shape == (31, 36) and after.shape == (31, 37)
    np.testing.assert_array_equal(after[:, :36], before)  # the same dynamics, limits and observation
    np.testing.assert_allclose(after[:, 36], np.arange(31) / 30, atol=1e-7)
    made = gym.make("LegibleReach-v2")
    assert made.observation_space.shape == (37,) and made.unwrapped.config.env_id == "LegibleReach-v2"
    assert gym.make("LegibleReach-v1").observation_space.shape == (36,)  # v1 as it was
    assert EnvConfig.from_dict(json.loads(json.dumps({**EnvConfig.v2().__dict__, "sampling": {}, "reward": {},
                                                      "limits": None}))).version == "v2"


def test_the_final_rule_pays_the_hold_bonus_over_the_episodes_last_second_only():
    """Over the last ``goal_precision_final_steps`` (25 by default; 10 here) steps it pays what ``"hold"`` pays, before
    them nothing, so a tool tip on the goal before the last second earns nothing for being early."""
    hold, _ = _reach_near_the_goal(HOLD_V2)
    final, _ = _reach_near_the_goal(FINAL_V2)
    held = np.array([i["reward_goal_precision"] for i in hold])
    paid = np.array([i["reward_goal_precision"] for i in final])
    assert np.all(held[:40] == 0.0) and held[41:].min() > 0.5  # within 3 cm from step 40 of 60 on
    assert np.all(paid[:50] == 0.0)
    assert paid[50:] == pytest.approx(held[50:])
    plain, _ = _reach_near_the_goal(PLAIN_V2)
    assert [i["reward"] for i in final] == pytest.approx([p["reward"] + b for p, b in zip(plain, paid, strict=True)])
    config = RewardConfig(goal_precision_weight=2.0, goal_precision_rule="final", goal_precision_final_steps=10)
    assert reward_from_quantities(0.01, 0.5, 0.0, 0.1, config, steps_left=10)["reward_goal_precision"] == 0.0
    assert reward_from_quantities(0.01, 0.5, 0.0, 0.1, config, steps_left=9)["reward_goal_precision"] == pytest.approx(
        config.goal_precision_weight * (1 - 0.01 / 0.03))
    with pytest.raises(ValueError, match="steps left"):
        reward_from_quantities(0.01, 0.5, 0.0, 0.1, config)
    with pytest.raises(ValueError, match="goal_precision_final_steps"):
        RewardConfig(goal_precision_final_steps=0)


def test_a_buffer_paid_by_the_hold_rule_is_paid_again_by_the_final_rule():
    """A start-from that switches the rule relabels its source's transitions (the time is in
    each observation): what the final rule's env pays for them."""
    _, (observations, following, rewards, dones) = _reach_near_the_goal(HOLD_V2)
    _, (_, _, paid_finally, _) = _reach_near_the_goal(FINAL_V2)
    relabelled = relabel_rewards(observations, following, rewards, dones, HOLD_V2, FINAL_V2)
    assert relabelled.reproduced == 1.0
    assert np.abs(relabelled.rewards - paid_finally).max() < 1e-4
    assert (rewards - paid_finally).max() > 0.5
    assert "reward.goal_precision_final_steps" in START_FROM_REWARD_FIELDS


def test_the_final_rule_needs_the_time_observed():
    final = RewardConfig(goal_precision_weight=0.5, goal_precision_rule="final")
    for make in (EnvConfig, EnvConfig.v0):
        with pytest.raises(ValueError, match="final rule.*v2"):
            make(reward=final)
    result = CliRunner().invoke(app, ["train", "sac", "--goal-precision-weight", "0.5", "--goal-precision-rule",
                                      "final", "--steps", "10", "--out", "/nonexistent/never"])
    words = " ".join(result.output.replace("│", " ").split())
    assert result.exit_code == 2 and "does not hold: use v2 (--env-version v2)" in words
    result = CliRunner().invoke(app, ["train", "sac", "--env-version", "v2", "--goal-precision-weight", "0.5",
                                      "--goal-precision-final-steps", "10", "--steps", "10"])
    assert result.exit_code == 2 and "needs --goal-precision-rule final" in " ".join(result.output.replace("│", " ").split())


def test_v2_runs_have_folders_of_their_own():
    assert default_run_dir(EnvConfig.v2(), 1) == default_run_dir(EnvConfig(), 1).parents[1] / "sac-v2" / "seed1"
    arc = RewardConfig(legibility_progress_weight=300.0, legibility_progress_rule="arc", goal_precision_weight=0.5)
    assert RUN_FOLDERS[run_kind(EnvConfig(reward=arc))] == "sac-legible-arc-precision"
    # The same reward on v2 is another kind, without a folder of its own (v1's policies cannot resume there).
    for reward in (arc, replace(arc, goal_precision_rule="final")):
        with pytest.raises(RunFolderError, match="LegibleReach-v2 have no default folder.*--out"):
            default_run_dir(EnvConfig.v2(reward=reward), 0)
    assert "(final rule)" in describe_training(FINAL_V2)


def test_a_v2_run_trains_its_planner_runs_on_v2_and_a_v1_run_cannot_start_it(tmp_path):
    v2 = replace(TINY, env=EnvConfig.v2(reward=FINAL_V2.reward))
    policy = train_sac(seed=0, steps=150, out_dir=tmp_path / "v2", config=v2, progress_bar=False)
    recorded = json.loads((tmp_path / "v2" / "config.json").read_text())["env"]
    assert recorded["version"] == "v2" and recorded["reward"]["goal_precision_rule"] == "final"
    planner = SACPlanner(policy)
    assert planner.env.config.version == "v2" and planner.model.observation_space.shape == (37,)
    trajectory = planner.plan(Scenario.on_the_way("side"))
    assert len(trajectory) > 1
    train_sac(seed=0, steps=150, out_dir=tmp_path / "v1", config=TINY, progress_bar=False)
    with pytest.raises(RunFolderError, match="version"):
        train_sac(seed=0, steps=300, out_dir=tmp_path / "from-v1", config=v2, start_from=tmp_path / "v1",
                  progress_bar=False)
