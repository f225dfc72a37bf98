"""A SAC run's replay buffer in a form small enough to ship with its checkpoint.

stable-baselines3 pickles the whole preallocated buffer (1M rows: 330 MB however few are filled),
so the runs' buffers were never committed, and a run resumed in a later session started from
``refill_replay_buffer``'s 10K steps of its own policy instead of the 100K-200K transitions it
had learned from. That costs a trained policy its precision: sac-arc-w450-demos seed 0, resumed at
160K with a refill, fell from 80-90% success at 2 cm (150-165K) to 40-65% (175-200K).

``save_replay_buffer`` keeps the filled rows only, in the order they were collected, compressed,
and each next observation only where it is not the following row's observation (an episode's
end): 5.0 MB for 40K transitions of sac-arc-w450-demos (about 25 MB at 200K, against 330 MB).
``load_replay_buffer`` puts them back into a buffer SB3 has allocated, exactly. Demonstrations
(``DemoMixReplayBuffer.demos``) are not stored: they are replayed from their library on resume.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

COLUMNS = ("observations", "actions", "rewards", "dones", "timeouts")


def _filled(buffer, name: str) -> np.ndarray:
    """Column ``name``'s filled rows, oldest first (a full buffer wraps at ``pos``)."""
    array = getattr(buffer, name)
    if not buffer.full:
        return array[: buffer.pos]
    return np.concatenate([array[buffer.pos:], array[: buffer.pos]])


def save_replay_buffer(buffer, path: str | Path) -> Path:
    """Write ``buffer``'s transitions to ``path`` (.npz) through a temporary file."""
    if getattr(buffer, "optimize_memory_usage", False):
        raise ValueError("a buffer with optimize_memory_usage keeps no next observations of its own; "
                         "save it with SB3's save_replay_buffer")
    path = Path(path)
    columns = {name: _filled(buffer, name) for name in COLUMNS}
    observations, following = columns["observations"], _filled(buffer, "next_observations")
    # Row i's next observation is row i+1's observation except where an episode ended.
    differs = np.ones(len(observations), dtype=bool)
    differs[:-1] = np.any(following[:-1] != observations[1:], axis=tuple(range(1, observations.ndim)))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npz")
    arrays: dict[str, Any] = {**columns, "next_differs": differs, "next_observations": following[differs]}
    np.savez_compressed(tmp, **arrays)
    tmp.replace(path)
    return path


def load_replay_buffer(buffer, path: str | Path) -> int:
    """Fill ``buffer`` (empty, allocated by SB3 with the run's shapes) from ``path``; returns the
    number of transitions. Raises ``ValueError`` for a file of another shape or one that does not fit."""
    path = Path(path)
    try:
        with np.load(path) as stored:
            columns = {name: stored[name] for name in (*COLUMNS, "next_differs", "next_observations")}
    except (OSError, KeyError, ValueError) as err:
        raise ValueError(f"replay buffer {path} cannot be read ({err}); delete it to resume with a refill") from err
    count = len(columns["actions"])
    if count > buffer.buffer_size:
        raise ValueError(f"replay buffer {path} holds {count} transitions, more than the run's buffer_size "
                         f"{buffer.buffer_size}")
    for name in COLUMNS:
        if columns[name].shape[1:] != getattr(buffer, name).shape[1:]:
            raise ValueError(f"replay buffer {path}: {name} has shape {columns[name].shape[1:]} per row, the "
                             f"run's buffer {getattr(buffer, name).shape[1:]}")
        getattr(buffer, name)[:count] = columns[name]
    following = np.empty_like(columns["observations"])
    following[:-1] = columns["observations"][1:]
    following[columns["next_differs"]] = columns["next_observations"]
    buffer.next_observations[:count] = following
    buffer.pos = count % buffer.buffer_size
    buffer.full = count == buffer.buffer_size
    return count
