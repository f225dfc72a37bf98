"""A buffer's rewards recomputed under another reward config (``planners.reward_relabel``): the
same as the new env pays for the same motions, and refused where the recorded config does not
reproduce the recorded rewards."""

import numpy as np
import pytest

from planners.reward_relabel import RelabelError, episode_bounds, relabel_rewards
from robot.env import EnvConfig, LegibleReachEnv
from robot.reward import RewardConfig

UNDISCOUNTED = dict(legibility_progress_weight=300.0, progress_discount_compensation=True,
                    progress_compensation_steps=25)
ARC = EnvConfig(reward=RewardConfig(legibility_progress_rule="arc", **UNDISCOUNTED), max_steps=40)
APPROACH = EnvConfig(reward=RewardConfig(legibility_progress_rule="arc-approach", **UNDISCOUNTED), max_steps=40)


def _collect(config: EnvConfig, episodes: int, seed: int = 3):
    """Transitions as SB3 stores them (obs, next obs, reward, done), of a jittery policy that
    heads for the goal: random torques around a pull towards it."""
    env = LegibleReachEnv(config)
    rng = np.random.default_rng(seed)
    rows: dict[str, list] = {"obs": [], "next": [], "reward": [], "done": []}
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        done = False
        while not done:
            action = np.clip(rng.normal(0.0, 0.6, 6), -1, 1)
            next_obs, reward, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
            for key, value in zip(rows, (obs, next_obs, reward, done), strict=True):
                rows[key].append(value)
            obs = next_obs
    return (np.array(rows["obs"], np.float32)[:, None], np.array(rows["next"], np.float32)[:, None],
            np.array(rows["reward"], np.float32)[:, None], np.array(rows["done"], np.float32)[:, None])


def test_relabelled_rewards_are_what_the_new_reward_pays_for_the_same_motions():
    observations, following, rewards, dones = _collect(ARC, episodes=4)
    _, _, paid_by_approach, _ = _collect(APPROACH, episodes=4)  # the same actions: the reward moves nothing
    relabelled = relabel_rewards(observations, following, rewards, dones, ARC, APPROACH)
    assert relabelled.episodes == 4 and relabelled.reproduced == 1.0
    assert relabelled.largest_difference < 1e-4
    assert relabelled.rewards.shape == rewards.shape and relabelled.rewards.dtype == np.float32
    assert np.abs(relabelled.rewards - paid_by_approach).max() < 1e-4
    assert np.abs(paid_by_approach - rewards).max() > 0.01  # the two rules did pay differently here


def test_a_buffer_whose_rewards_the_recorded_config_does_not_pay_is_refused():
    observations, following, rewards, dones = _collect(ARC, episodes=2)
    plain = EnvConfig(max_steps=40)  # Eq. 1: not what paid these rewards
    with pytest.raises(RelabelError, match="reproduces only"):
        relabel_rewards(observations, following, rewards, dones, plain, APPROACH)


def test_episodes_are_told_apart_by_their_dones_and_a_last_unfinished_one_is_kept():
    assert episode_bounds(np.array([0, 0, 1, 0, 1, 0])) == [(0, 3), (3, 5), (5, 6)]
    assert episode_bounds(np.array([0, 0])) == [(0, 2)]
    # An episode cut short (a run stopped and resumed from a reset) has no done: its next
    # observation is not the following row's.
    observations = np.array([[0.0], [1.0], [2.0], [9.0], [10.0]])
    following = np.array([[1.0], [2.0], [3.0], [10.0], [11.0]])
    assert episode_bounds(np.zeros(5), observations, following) == [(0, 3), (3, 5)]


def test_an_episode_cut_short_is_relabelled_from_its_own_start():
    observations, following, rewards, dones = _collect(ARC, episodes=2)
    cut = np.r_[0:25, 40:80]  # the first episode stopped after 25 steps, the next one from its reset
    relabelled = relabel_rewards(observations[cut], following[cut], rewards[cut], dones[cut], ARC, ARC)
    assert relabelled.episodes == 2 and relabelled.largest_difference < 1e-4
