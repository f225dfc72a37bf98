"""A SAC run's checkpoint and what goes with it: the replay buffer saved beside it
(``planners.replay_store``) and put back on a resume, or refilled where a run's buffer was not
kept, and the learning curve cut back to the checkpoint a run goes on from."""

from __future__ import annotations

import csv
from pathlib import Path

from planners.replay_store import load_replay_buffer, save_replay_buffer

REPLAY_BUFFER = "replay_buffer.npz"  # the transitions so far, small enough to commit (planners.replay_store)
LEGACY_REPLAY_BUFFER = "replay_buffer.pkl"  # SB3's pickle of the whole 1M-row buffer (330 MB), git-ignored


def save_checkpoint(model, out_dir: Path, buffer_path: Path) -> None:
    """``checkpoint.zip`` and the replay buffer beside it, each through a temporary file."""
    tmp = out_dir / "checkpoint.tmp.zip"
    model.save(tmp)
    tmp.replace(out_dir / "checkpoint.zip")
    save_replay_buffer(model.replay_buffer, buffer_path)


def refill_replay_buffer(model, steps: int) -> None:
    """Fill ``model``'s (empty) replay buffer with ``steps`` transitions of its own stochastic
    policy, as training would collect them, and count them as training steps. Updating a trained
    policy from an empty buffer overfits its critics to a handful of transitions, and a new run's
    random-action warm-up fills the buffer with motions far from the policy's: either way success
    fell from 95-100% to 50-65% within 5K steps of a resume (seed 0 of sac-v1 and sac-legible)."""
    model._last_obs = model.env.reset()
    for _ in range(steps):
        action, _ = model.predict(model._last_obs, deterministic=False)
        buffer_action = model.policy.scale_action(action)
        new_obs, rewards, dones, infos = model.env.step(action)
        model._store_transition(model.replay_buffer, buffer_action, new_obs, rewards, dones, infos)
    model.num_timesteps += steps


def restore_replay_buffer(model, origin: Path, refill: int) -> bool:
    """Put back the replay buffer saved beside ``origin``'s checkpoint (True), or refill one with
    ``refill`` steps of the policy's own actions (``refill_replay_buffer``; False)."""
    buffer_path, legacy = origin / REPLAY_BUFFER, origin / LEGACY_REPLAY_BUFFER
    if buffer_path.exists():
        count = load_replay_buffer(model.replay_buffer, buffer_path)
        print(f"[sac] {count} transitions back from {buffer_path}")
    elif legacy.exists():  # SB3's pickle, written by runs before the compact buffer
        model.load_replay_buffer(legacy)
    else:
        print(f"[sac] replay buffer {buffer_path} not found: refilling one with {refill} "
              "steps of the policy's own actions before updates resume")
        refill_replay_buffer(model, refill)
        return False
    return True


def keep_curve_rows(source: Path, curve_path: Path, timesteps: int, columns: list[str]) -> float:
    """Write ``source``'s learning-curve rows up to ``timesteps`` to ``curve_path`` (the same
    file on a resume); returns the wall-clock minutes they end at (0 without a curve)."""
    if not source.exists():
        return 0.0
    rows = [r for r in csv.DictReader(source.open()) if int(r["timesteps"]) <= timesteps]
    with curve_path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    return float(rows[-1]["wall_minutes"]) if rows else 0.0
