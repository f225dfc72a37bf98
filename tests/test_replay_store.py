"""The compact replay buffer a run ships with its checkpoint: every transition comes back exactly,
in the order it was collected, episode ends and a wrapped (full) buffer included."""

import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer

from planners.replay_store import load_replay_buffer, save_replay_buffer

OBSERVATIONS = spaces.Box(-10, 10, shape=(5,), dtype=np.float32)
ACTIONS = spaces.Box(-1, 1, shape=(2,), dtype=np.float32)


def filled_buffer(size: int, transitions: int, episode: int = 7) -> ReplayBuffer:
    """``transitions`` steps of episodes of ``episode`` steps: each step's next observation is the
    following step's observation except at an episode's end (a reset draws a new one)."""
    rng = np.random.default_rng(0)
    buffer = ReplayBuffer(size, OBSERVATIONS, ACTIONS, device="cpu")
    obs = rng.normal(size=(1, 5)).astype(np.float32)
    for step in range(transitions):
        following = rng.normal(size=(1, 5)).astype(np.float32)
        done = (step + 1) % episode == 0
        buffer.add(obs, following, rng.uniform(-1, 1, size=(1, 2)).astype(np.float32),
                   np.array([rng.normal()]), np.array([done]), [{"TimeLimit.truncated": done and step % 2 == 0}])
        obs = rng.normal(size=(1, 5)).astype(np.float32) if done else following
    return buffer


COLUMNS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


@pytest.mark.parametrize("size, transitions", [(100, 60), (50, 50), (40, 93)])  # part full, exactly full, wrapped
def test_every_transition_comes_back_exactly(tmp_path, size, transitions):
    saved = filled_buffer(size, transitions)
    path = save_replay_buffer(saved, tmp_path / "replay_buffer.npz")
    loaded = ReplayBuffer(size, OBSERVATIONS, ACTIONS, device="cpu")
    assert load_replay_buffer(loaded, path) == min(size, transitions)
    assert loaded.size() == saved.size() and loaded.full == saved.full
    order = np.arange(saved.size())
    if saved.full:  # oldest first: the stored order starts at the wrapped buffer's position
        order = np.roll(np.arange(size), -saved.pos)
    for name in COLUMNS:
        np.testing.assert_array_equal(getattr(loaded, name)[: saved.size()], getattr(saved, name)[order], err_msg=name)
    # After the episode ends, only their next observations are stored apart.
    with np.load(path) as stored:
        assert stored["next_observations"].shape[0] == stored["next_differs"].sum() < saved.size() // 2


def test_only_the_filled_rows_are_stored(tmp_path):
    """SB3 pickles all the rows it allocated (a run's 1M); the compact file holds the filled ones,
    each next observation once: under a tenth of the pickle for a buffer a tenth full."""
    import pickle

    buffer = filled_buffer(20_000, 2_000)
    compact = save_replay_buffer(buffer, tmp_path / "b.npz").stat().st_size
    assert compact * 10 < len(pickle.dumps(buffer))


def test_a_buffer_that_does_not_fit_is_refused_with_the_reason(tmp_path):
    path = save_replay_buffer(filled_buffer(100, 60), tmp_path / "b.npz")
    with pytest.raises(ValueError, match="more than the run's buffer_size 10"):
        load_replay_buffer(ReplayBuffer(10, OBSERVATIONS, ACTIONS, device="cpu"), path)
    other = spaces.Box(-1, 1, shape=(3,), dtype=np.float32)
    with pytest.raises(ValueError, match="observations has shape"):
        load_replay_buffer(ReplayBuffer(100, other, ACTIONS, device="cpu"), path)
    (tmp_path / "broken.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="cannot be read"):
        load_replay_buffer(ReplayBuffer(100, OBSERVATIONS, ACTIONS, device="cpu"), tmp_path / "broken.npz")
