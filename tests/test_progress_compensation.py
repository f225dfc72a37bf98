"""The progress term's discount compensation: step k pays gamma^-k, so that the learner's
discounted return from the start holds the path's undiscounted progress integral."""

import numpy as np
import pytest

from planners.sac import SACConfig
from planners.sac_runs import RunFolderError, describe_training, run_kind
from robot.env import EnvConfig, LegibleReachEnv
from robot.kinematics import InverseKinematics
from robot.reward import RewardConfig
from robot.rollout import rollout
from robot.scenario import Scenario


def _progress_payments(reward: RewardConfig) -> list[dict]:
    """Every step's info along one scripted reach (position control, the same path each call)."""
    env = LegibleReachEnv(control_mode="position", reward=reward)
    scenario = Scenario.on_the_way("side")
    env.reset(options={"scenario": scenario})
    start_q, orientation = env.data.qpos[:6].copy(), env.tool_tip()[1]
    goal_q, _ = InverseKinematics().solve(np.asarray(scenario.goal) + [0, 0, 0.02], orientation, start_q)
    path = [start_q + (goal_q - start_q) * min(1.0, k / 30) for k in range(45)]
    seen: list[dict] = []
    rollout(env, lambda _obs, step: path[min(step, len(path) - 1)], scenario, "test", on_step=seen.append)
    return seen


@pytest.mark.parametrize("gamma", [0.95, 0.99])
def test_the_discounted_return_of_the_compensated_term_is_the_undiscounted_integral(gamma):
    plain = _progress_payments(RewardConfig(legibility_progress_weight=300.0, legibility_progress_rule="arc",
                                            shaping_discount=gamma))
    compensated = _progress_payments(RewardConfig(legibility_progress_weight=300.0, legibility_progress_rule="arc",
                                                  shaping_discount=gamma, progress_discount_compensation=True))
    assert len(plain) == len(compensated) == 100
    paid = np.array([info["reward_legibility_progress"] for info in plain])
    assert np.count_nonzero(paid) > 10  # the path makes progress over many steps
    factors = np.array([info["progress_compensation"] for info in compensated])
    np.testing.assert_allclose(factors, gamma ** -np.arange(100.0))
    discounted = sum(gamma**k * info["reward_legibility_progress"] for k, info in enumerate(compensated))
    assert discounted == pytest.approx(paid.sum(), rel=1e-9)
    # Everything else is the same reward: the other terms and the sum.
    for before, after in zip(plain, compensated, strict=True):
        assert after["reward_goal"] == before["reward_goal"]
        assert after["reward"] - after["reward_legibility_progress"] == pytest.approx(
            before["reward"] - before["reward_legibility_progress"])
    assert "progress_compensation" not in plain[0]


def test_a_capped_compensation_undiscounts_the_first_steps_only():
    capped = _progress_payments(RewardConfig(legibility_progress_weight=300.0, legibility_progress_rule="arc",
                                             progress_discount_compensation=True, progress_compensation_steps=25))
    factors = np.array([info["progress_compensation"] for info in capped])
    np.testing.assert_allclose(factors, 0.95 ** -np.minimum(np.arange(100.0), 25))
    with pytest.raises(ValueError, match="positive number of steps"):
        RewardConfig(legibility_progress_weight=300.0, progress_discount_compensation=True, progress_compensation_steps=0)
    with pytest.raises(ValueError, match="needs progress_discount_compensation"):
        RewardConfig(legibility_progress_weight=300.0, progress_compensation_steps=25)
    env = EnvConfig(reward=RewardConfig(legibility_progress_weight=300.0, progress_discount_compensation=True,
                                        progress_compensation_steps=25))
    assert describe_training(env).endswith("progress term undiscounted over its first 25 steps")


def test_the_compensation_needs_the_progress_term_and_the_learners_gamma():
    with pytest.raises(ValueError, match="needs legibility_progress_weight"):
        RewardConfig(progress_discount_compensation=True)
    reward = RewardConfig(legibility_progress_weight=300.0, legibility_progress_rule="arc",
                          progress_discount_compensation=True)  # shaping_discount 0.95, Table I's gamma
    SACConfig(env=EnvConfig(reward=reward))
    with pytest.raises(ValueError, match="must equal gamma"):
        SACConfig(gamma=0.99, env=EnvConfig(reward=reward))
    env = EnvConfig(reward=reward)
    assert describe_training(env).endswith("progress term undiscounted")
    with pytest.raises(RunFolderError, match="--out"):  # no default folder of its own
        run_kind(env)
