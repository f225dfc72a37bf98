"""The bonus for holding the tool tip on the goal (``RewardConfig.goal_precision_weight``): w on
the goal, falling linearly to 0 at ``goal_precision_radius``, in ``info`` by name; a run may start
from another's checkpoint with it switched on, the source's buffered rewards paid again with it."""

from dataclasses import replace

import numpy as np
import pytest

from planners.reward_relabel import relabel_rewards
from planners.sac_runs import RUN_FOLDERS, START_FROM_REWARD_FIELDS, describe_training, run_kind
from robot.env import EnvConfig, LegibleReachEnv
from robot.kinematics import InverseKinematics
from robot.reward import RewardConfig, goal_precision_bonus, reward_from_quantities
from robot.scenario import Scenario
from tests.test_reward_relabel import ARC


def test_the_bonus_is_its_weight_on_the_goal_and_falls_linearly_to_zero_at_its_radius():
    config = RewardConfig(goal_precision_weight=2.0, goal_precision_radius=0.03)
    assert goal_precision_bonus([0.0, 0.015, 0.03, 0.2], config) == pytest.approx([2.0, 1.0, 0.0, 0.0])
    near = reward_from_quantities(0.01, 0.5, 0.0, 0.1, config)
    assert near["reward_goal_precision"] == pytest.approx(2.0 * (1 - 0.01 / 0.03))
    assert near["reward"] == pytest.approx(near["reward_goal"] + near["reward_goal_precision"])
    assert "reward_goal_precision" not in reward_from_quantities(0.01, 0.5, 0.0, 0.1, RewardConfig())  # off: Eq. 1


@pytest.mark.parametrize("options", [{"goal_precision_weight": -1.0}, {"goal_precision_radius": 0.0}])
def test_a_negative_weight_or_an_empty_radius_is_refused(options):
    with pytest.raises(ValueError, match="goal_precision"):
        RewardConfig(**options)


def _reach_near_the_goal(config: EnvConfig):
    """A position-controlled reach that ends 1 cm above the goal: the env's ``info`` per step and
    its transitions as SB3 stores them (obs, next obs, reward, done)."""
    env = LegibleReachEnv(config)
    scenario = Scenario.on_the_way("side")
    env.reset(options={"scenario": scenario})
    start_q, (_, quat) = env.data.qpos[:6].copy(), env.tool_tip()
    near, _ = InverseKinematics().solve(np.asarray(scenario.goal) + [0, 0, 0.01], quat, start_q)
    path = [start_q + (near - start_q) * min(1.0, k / 40) for k in range(60)]
    obs, _ = env.reset(options={"scenario": scenario})
    infos, rows = [], []
    for step in range(config.max_steps):
        following, reward, terminated, truncated, info = env.step(path[min(step, len(path) - 1)])
        infos.append(info)
        rows.append((obs, following, reward, terminated or truncated))
        obs = following
    columns = [np.array([row[k] for row in rows], np.float32)[:, None] for k in range(4)]
    return infos, columns


PLAIN = replace(ARC, control_mode="position", max_steps=60)
PRECISE = replace(PLAIN, reward=replace(ARC.reward, goal_precision_weight=2.0))


def test_the_env_pays_the_bonus_only_near_the_goal_and_adds_it_to_eq_1():
    """The bonus is w (1 - d/r) at every step, 0 until the tip is within r, and the reward is the
    rest's plus it."""
    plain, _ = _reach_near_the_goal(PLAIN)
    precise, _ = _reach_near_the_goal(PRECISE)
    d_goal = np.array([i["d_goal"] for i in precise])
    bonus = np.array([i["reward_goal_precision"] for i in precise])
    assert d_goal[-1] < 0.015  # the reach settled near the goal
    assert bonus == pytest.approx(2.0 * np.maximum(1 - d_goal / 0.03, 0.0))
    assert bonus[0] == 0.0 and bonus[-1] > 1.0
    assert [i["reward"] for i in precise] == pytest.approx([p["reward"] + b for p, b in zip(plain, bonus, strict=True)])


def test_a_run_with_the_bonus_has_its_own_kind_and_may_start_from_one_without_it():
    arc = EnvConfig(reward=RewardConfig(legibility_progress_weight=300.0, legibility_progress_rule="arc"))
    precise = replace(arc, reward=replace(arc.reward, goal_precision_weight=2.0))
    assert RUN_FOLDERS[run_kind(precise)] == "sac-legible-arc-precision" != RUN_FOLDERS[run_kind(arc)]
    assert "precision bonus 2 within 3 cm" in describe_training(precise)
    assert {"reward.goal_precision_weight", "reward.goal_precision_radius"} <= set(START_FROM_REWARD_FIELDS)
    # The relabel pays the source's transitions again with the bonus: what the new env pays for them.
    _, (observations, following, rewards, dones) = _reach_near_the_goal(PLAIN)
    _, (_, _, paid_with_bonus, _) = _reach_near_the_goal(PRECISE)
    relabelled = relabel_rewards(observations, following, rewards, dones, PLAIN, PRECISE)
    assert relabelled.reproduced == 1.0
    assert np.abs(relabelled.rewards - paid_with_bonus).max() < 1e-4
    assert (paid_with_bonus - rewards).max() > 1.0  # the bonus was paid on these transitions


def test_the_closest_rule_pays_each_new_closest_approach_once():
    """Under ``goal_precision_rule="closest"`` a step earns the bonus's rise from the closest
    approach before it to the one after it: nothing for holding still or coming back, and over the
    episode w * B(closest approach), however long the tip stays there."""
    closest = replace(PLAIN, reward=replace(PRECISE.reward, goal_precision_rule="closest"))
    infos, _ = _reach_near_the_goal(closest)
    d_goal = np.array([i["d_goal"] for i in infos])
    paid = np.array([i["reward_goal_precision"] for i in infos])
    best = np.minimum.accumulate(d_goal)
    assert paid.sum() == pytest.approx(2.0 * (1 - best[-1] / 0.03))
    assert paid == pytest.approx(np.diff(2.0 * np.maximum(1 - np.concatenate([[1.0], best]) / 0.03, 0.0)))
    assert np.all(paid >= 0) and paid[45:].sum() < 0.01  # settled: holding there earns nothing more
    hold, _ = _reach_near_the_goal(PRECISE)
    assert sum(i["reward_goal_precision"] for i in hold) > 10 * paid.sum()  # the hold rule pays every step there
    assert "closest rule" in describe_training(closest)
    with pytest.raises(ValueError, match="goal_precision_rule"):
        RewardConfig(goal_precision_rule="sometimes")
