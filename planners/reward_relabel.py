"""A replay buffer's rewards recomputed under another reward config, so that a run started from
another run's checkpoint with a changed reward keeps the transitions it learned from.

A resume without its buffer refills one with 10K steps of the policy (``refill_replay_buffer``),
and that costs a trained policy its precision (docs/planners.md: 98% to 83% training-time success
after a refill; a start from ``sac-undiscounted``'s 150K checkpoint with a refill fell from
80-95% to 57-77% within 5K updates). The observation holds everything the reward reads (the
tool tip's pose, the goal, the distraction, the viewing direction), and the buffer keeps each
episode's transitions in order from its reset, so every reward can be paid again under a new
config by replaying the episode's observations through the env (``LegibleReachEnv.replay_observation``:
the env's own reward code, the progress term's path and closest distance carried along).

Before any reward is replaced the buffer's recorded rewards are recomputed under the config
they were paid under; ``relabel_rewards`` refuses where they are not reproduced (the viewpoint
cannot be told from the observation, episodes are not whole, or the recorded config is not the
one that paid them), so a relabelled buffer is the one the new reward would have filled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot.env import EnvConfig, LegibleReachEnv
from robot.scenario import Scenario
from robot.viewpoint import Viewpoint

# Rewards are stored as float32 and recomputed from float32 observations: a step's reward is
# reproduced to about 1e-5; an indicator term (the distraction's radius, the table) may flip where
# the stored tool tip lies on its threshold, so a few rows in a million may differ by more.
REPRODUCED_TOLERANCE = 1e-3
MOST_ROWS = 0.999


class RelabelError(ValueError):
    """A buffer whose rewards cannot be recomputed faithfully."""


@dataclass(frozen=True)
class Relabelled:
    rewards: np.ndarray  # (n, 1) float32, as SB3 stores them
    episodes: int
    reproduced: float  # share of rows whose recorded reward the recorded config reproduces
    largest_difference: float  # the largest |recomputed - recorded| under the recorded config
    mean_change: float  # mean new - recorded reward per row


def _viewpoint_of(encoding: np.ndarray, candidates: dict[str, np.ndarray]) -> Viewpoint:
    for name, preset in candidates.items():
        if np.allclose(encoding, preset, atol=1e-6):
            return Viewpoint.preset(name)
    raise RelabelError(f"an episode's viewing direction {np.round(encoding, 4).tolist()} is none of the presets "
                       f"{', '.join(candidates)}: its viewpoint (and so its projection) cannot be told from the "
                       "observation")


def episode_bounds(dones: np.ndarray, observations: np.ndarray | None = None,
                   next_observations: np.ndarray | None = None) -> list[tuple[int, int]]:
    """(first row, row after the last) of each episode: rows up to and including a done, and,
    given the observations, up to a row whose next observation is not the following row's (an
    episode cut short where a run stopped and resumed from a reset)."""
    done = np.asarray(dones).reshape(-1) > 0.5
    count = len(done)
    if count == 0:
        return []
    if observations is not None and next_observations is not None:
        following = np.asarray(next_observations).reshape(count, -1)[:-1]
        done[:-1] |= np.any(following != np.asarray(observations).reshape(count, -1)[1:], axis=1)
    ends = (np.flatnonzero(done) + 1).tolist()
    if not ends or ends[-1] != count:
        ends.append(count)  # a last episode not yet ended
    return list(zip([0, *ends[:-1]], ends, strict=True))


def _episode_rewards(envs: tuple[LegibleReachEnv, ...], observations: np.ndarray, next_observations: np.ndarray,
                     candidates: dict[str, np.ndarray]) -> list[np.ndarray]:
    """One episode's rewards under each of ``envs``' reward configs, its scene read from its first
    observation."""
    first = observations[0].astype(float)
    scenario = Scenario(tuple(first[19:22]), tuple(first[22:25]), _viewpoint_of(first[33:36], candidates))
    paid = []
    for env in envs:
        env.reset(options={"scenario": scenario, "qpos": first[0:6]})
        paid.append(np.array([env.replay_observation(obs)["reward"] for obs in next_observations]))
    return paid


def relabel_rewards(observations: np.ndarray, next_observations: np.ndarray, rewards: np.ndarray,
                    dones: np.ndarray, recorded: EnvConfig, wanted: EnvConfig) -> Relabelled:
    """The rewards ``wanted``'s reward config pays for the buffer's transitions (rows oldest
    first, one env: SB3's arrays with their env axis), checked first against the ``rewards``
    recorded under ``recorded``. Raises ``RelabelError`` where they are not reproduced."""
    observations, next_observations = observations.reshape(len(observations), -1), next_observations.reshape(
        len(next_observations), -1)
    if recorded.sampling.viewpoint_range is not None or wanted.sampling.viewpoint_range is not None:
        raise RelabelError("a run on continuous viewpoints: the perspective distance of an episode's viewpoint "
                           "is not in the observation, so its rewards cannot be recomputed")
    recorded_rewards = np.asarray(rewards, float).reshape(-1)
    names = tuple(dict.fromkeys((*recorded.sampling.viewpoints, *wanted.sampling.viewpoints)))
    candidates = {name: Viewpoint.preset(name).encoding() for name in names}
    envs = (LegibleReachEnv(recorded), LegibleReachEnv(wanted))
    again, new = np.empty(len(recorded_rewards)), np.empty(len(recorded_rewards))
    bounds = episode_bounds(dones, observations, next_observations)
    for start, end in bounds:
        again[start:end], new[start:end] = _episode_rewards(envs, observations[start:end],
                                                            next_observations[start:end], candidates)
    difference = np.abs(again - recorded_rewards)
    reproduced = float(np.mean(difference <= REPRODUCED_TOLERANCE)) if len(difference) else 1.0
    if reproduced < MOST_ROWS:
        raise RelabelError(f"the recorded config reproduces only {reproduced:.2%} of the buffer's rewards (within "
                           f"{REPRODUCED_TOLERANCE}; largest difference {difference.max():.3g}): these rewards were "
                           "not paid by it, so they cannot be replaced")
    return Relabelled(new.astype(np.float32).reshape(-1, 1), len(bounds), reproduced,
                      float(difference.max()) if len(difference) else 0.0,
                      float(np.mean(new - recorded_rewards)) if len(new) else 0.0)


def relabel_buffer(buffer, recorded: EnvConfig, wanted: EnvConfig) -> Relabelled:
    """Replace the rewards of ``buffer`` (an SB3 replay buffer filled by ``load_replay_buffer``:
    its rows oldest first from row 0) by ``wanted``'s (``relabel_rewards``)."""
    if buffer.full:
        raise RelabelError("a full (wrapped) replay buffer: its oldest episode may have lost its first rows")
    count = buffer.pos
    relabelled = relabel_rewards(buffer.observations[:count], buffer.next_observations[:count],
                                 buffer.rewards[:count], buffer.dones[:count], recorded, wanted)
    buffer.rewards[:count] = relabelled.rewards
    return relabelled
