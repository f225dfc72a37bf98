"""The expert's demonstrations as SAC experience (planners.sac_demos): replayed through the
real env's torque actions, mixed into every batch, kept through a resume."""

import json

import numpy as np
import pytest
from gymnasium import spaces

from planners.demos import DemoLibrary, write_index
from planners.sac_demos import (
    DemoMixReplayBuffer,
    DemoTransitions,
    TrackingConfig,
    cached_demonstration_transitions,
    track_demonstration,
    within_headroom,
)
from robot.env import EnvConfig, LegibleReachEnv
from robot.limits import XARM6_LIMITS, motion_peaks
from robot.paths import shipped
from robot.reward import RewardConfig

ARC = EnvConfig(reward=RewardConfig(legibility_progress_weight=150.0, legibility_progress_rule="arc"))
LIBRARY = shipped("data", "demos-views")


@pytest.fixture(scope="module")
def fast_side_demo():
    """A side demonstration whose recorded pace (joint 3 at 3.07 rad/s) is beyond what the motor
    can follow: replayed at that pace, the tracker fell behind and strayed 70 cm."""
    demo = DemoLibrary.load(LIBRARY).get(0)
    assert demo.scenario.viewpoint.label == "side"
    assert np.abs(np.diff(demo.joints, axis=0) / np.diff(demo.times)[:, None]).max() > 3.0
    return demo


def test_the_reference_is_the_recorded_path_timed_within_the_headroom(fast_side_demo):
    reference = within_headroom(fast_side_demo, ARC, 0.8)
    peaks = motion_peaks(reference.times, reference.joints, reference.tip_positions, XARM6_LIMITS)
    assert peaks.joint_speed <= 0.8 * np.pi * 1.01 and peaks.tool_speed <= 0.8 * 1.01
    # as fast as the headroom allows: far sooner than the recording's own 2.9 s
    assert reference.duration < 1.5
    assert np.allclose(reference.joints[-1], fast_side_demo.joints[-1], atol=1e-6)


def test_a_replay_follows_the_recording_with_the_envs_own_transitions(fast_side_demo):
    replay = track_demonstration(fast_side_demo, ARC)
    assert len(replay) == ARC.max_steps
    assert replay.tracking_error[0] < 0.01 and bool(replay.reached[0])
    assert np.all(np.abs(replay.actions) <= 1.0)
    # The same actions in a fresh env give the same observations and rewards: nothing recomputed.
    env = LegibleReachEnv(ARC)
    obs, _ = env.reset(options={"scenario": fast_side_demo.scenario})
    assert np.allclose(obs, replay.observations[0])
    for i, action in enumerate(replay.actions):
        obs, reward, *_ = env.step(action)
        assert np.allclose(obs, replay.next_observations[i], atol=1e-6)
        assert reward == pytest.approx(float(replay.rewards[i]), abs=1e-4)


def test_without_headroom_the_tracker_cannot_follow(fast_side_demo):
    """What the headroom is for: at 0.95 of the limits the replay strays (the motor's torque
    vanishes near 180 deg/s), at 0.8 it stays within a centimetre."""
    assert track_demonstration(fast_side_demo, ARC, TrackingConfig(headroom=0.95)).tracking_error[0] > 0.05


def _buffer(fraction):
    box = spaces.Box(-np.inf, np.inf, (36,), np.float32)
    actions = spaces.Box(-1.0, 1.0, (6,), np.float32)
    buffer = DemoMixReplayBuffer(1_000, box, actions, "cpu", demo_fraction=fraction)
    for _ in range(300):  # the agent's own transitions: reward 0
        buffer.add(np.zeros((1, 36), np.float32), np.zeros((1, 36), np.float32), np.zeros((1, 6), np.float32),
                   np.zeros(1), np.zeros(1), [{}])
    n = 50  # demonstrations: reward 1
    shown = DemoTransitions(np.ones((n, 36), np.float32), np.ones((n, 6), np.float32) * 0.5, np.ones(n, np.float32),
                            np.ones((n, 36), np.float32), np.zeros(n, bool), np.zeros(1), np.ones(1, bool))
    buffer.set_demonstrations(shown)
    return buffer


def test_the_buffer_fills_its_fraction_of_every_batch_from_the_demonstrations():
    batch = _buffer(0.5).sample(256)
    assert batch.rewards.shape == (256, 1) and int(batch.rewards.sum()) == 128
    assert np.allclose(batch.actions[batch.rewards[:, 0] == 1].numpy(), 0.5)
    assert int(_buffer(0.25).sample(100).rewards.sum()) == 25
    assert int(_buffer(0.0).sample(100).rewards.sum()) == 0
    with pytest.raises(ValueError, match="demo_fraction"):
        _buffer(1.0)


@pytest.fixture()
def tiny_library(tmp_path, fast_side_demo):
    folder = tmp_path / "demos"
    folder.mkdir()
    top = next(d for d in DemoLibrary.load(LIBRARY).all() if d.scenario.viewpoint.label == "top")
    entries = [("side.npz", fast_side_demo), ("top.npz", top)]
    for name, demo in entries:
        demo.save(folder / name)
    write_index(folder, entries)
    return folder


def test_replays_are_cached_under_a_key_of_what_they_depend_on(tiny_library, tmp_path):
    cache = tmp_path / "cache"
    first = cached_demonstration_transitions(tiny_library, ARC, cache_dir=cache)
    assert len(first) == 2 * ARC.max_steps and len(list(cache.glob("*.npz"))) == 1
    again = cached_demonstration_transitions(tiny_library, ARC, cache_dir=cache)
    assert np.array_equal(first.actions, again.actions) and len(list(cache.glob("*.npz"))) == 1
    side_only = cached_demonstration_transitions(tiny_library, ARC, viewpoints=("side",), cache_dir=cache)
    assert len(side_only) == ARC.max_steps and len(list(cache.glob("*.npz"))) == 2
    assert sorted(p.name.startswith(".") for p in cache.iterdir()) == [False, False], "no temporary file is left"
    with pytest.raises(ValueError, match="no demonstrations"):
        cached_demonstration_transitions(tiny_library, ARC, viewpoints=("-45,30",), cache_dir=cache)


def test_training_with_demonstrations_keeps_them_through_a_resume(tiny_library, tmp_path, monkeypatch, capsys):
    from dataclasses import replace

    from stable_baselines3 import SAC

    from planners.replay_store import load_replay_buffer
    from planners.sac import train_sac
    from planners.sac_variants import SACArcDemosPlanner
    from robot.scenario import Scenario
    from tests.test_sac import TINY

    monkeypatch.setenv("LEGIBLE_DATA_DIR", str(tmp_path / "runtime"))
    config = replace(TINY, env=ARC, demonstrations=str(tiny_library), resume_refill=60)
    out = tmp_path / "seed0"
    train_sac(seed=0, steps=150, out_dir=out, config=config, progress_bar=False)
    assert json.loads((out / "config.json").read_text())["demonstrations"] == str(tiny_library)
    capsys.readouterr()
    # The shipped buffer holds the policy's own transitions; the demonstrations are shown again.
    policy = train_sac(seed=0, steps=300, out_dir=out, config=config, progress_bar=False, resume=True)
    printed = capsys.readouterr().out
    assert "150 transitions back from" in printed and "refilling" not in printed
    assert f"{2 * ARC.max_steps} transitions from 2 of 2 demonstrations" in printed
    model = SAC.load(out / "checkpoint.zip", device="cpu")
    assert isinstance(model.replay_buffer, DemoMixReplayBuffer)
    assert load_replay_buffer(model.replay_buffer, out / "replay_buffer.npz") == 300
    assert model.replay_buffer.demos is None  # not stored: replayed from the library on every resume
    trajectory = SACArcDemosPlanner(policy).plan(Scenario.on_the_way("side"))
    assert trajectory.planner == "sac-arc-demos" and len(trajectory) > 1


def test_train_sac_with_demonstrations_rejects_bad_input(tmp_path):
    from tests.test_planners_cli import invoke

    out = tmp_path / "run"
    result, output = invoke("train", "sac", "--steps", "150", "--demos", str(tmp_path / "none"), "--out", str(out))
    assert result.exit_code == 1 and "none" in output and not out.exists()
    result, output = invoke("train", "sac", "--steps", "150", "--demos", str(LIBRARY), "--demo-fraction", "1",
                            "--out", str(out))
    assert result.exit_code == 2 and "demo_fraction" in output and not out.exists()


def test_the_shipped_library_is_followed_within_a_centimetre():
    """Two shipped demonstrations from each view (a run replays the whole library at its start
    and leaves out any replay that strays over 2 cm, and says how closely it followed them)."""
    library = DemoLibrary.load(LIBRARY).all()
    for view in ("side", "top"):
        demos = [d for d in library if d.scenario.viewpoint.label == view][1:3]
        errors = [track_demonstration(demo, ARC).tracking_error[0] for demo in demos]
        assert max(errors) < 0.01, (view, errors)


def test_a_changed_library_is_replayed_again(tiny_library, tmp_path, fast_side_demo):
    from dataclasses import replace

    cache = tmp_path / "cache"
    cached_demonstration_transitions(tiny_library, ARC, viewpoints=("side",), cache_dir=cache)
    edited = replace(fast_side_demo, info={"edited": True})
    edited.save(tiny_library / "side.npz")
    write_index(tiny_library, [("side.npz", edited), ("top.npz", DemoLibrary.load(tiny_library).get(1))])
    cached_demonstration_transitions(tiny_library, ARC, viewpoints=("side",), cache_dir=cache)
    assert len(list(cache.glob("*.npz"))) == 2


def test_demo_viewpoints_all_shows_the_drawn_viewpoints_demonstrations_too(tmp_path, fast_side_demo, monkeypatch):
    """`--demo-viewpoints all` (for a continuous-view run) replays every demonstration in the
    library, recorded as ``demo_viewpoints: null``; the default shows side and top only."""
    from tests.test_planners_cli import invoke

    monkeypatch.setenv("LEGIBLE_DATA_DIR", str(tmp_path / "runtime"))
    drawn = next(d for d in DemoLibrary.load(LIBRARY).all() if d.scenario.viewpoint.label not in ("side", "top"))
    folder = tmp_path / "demos"
    folder.mkdir()
    entries = [("side.npz", fast_side_demo), ("drawn.npz", drawn)]
    for name, demo in entries:
        demo.save(folder / name)
    write_index(folder, entries)
    common = ("train", "sac", "--steps", "100", "--eval-every", "100", "--eval-episodes", "1", "--demos", str(folder))
    result, output = invoke(*common, "--demo-viewpoints", "all", "--out", str(tmp_path / "all"))
    assert result.exit_code == 0, output
    assert "transitions from 2 of 2 demonstrations" in output
    assert json.loads((tmp_path / "all" / "config.json").read_text())["demo_viewpoints"] is None
    result, output = invoke(*common, "--out", str(tmp_path / "two"))
    assert result.exit_code == 0, output
    assert "transitions from 1 of 1 demonstrations" in output
    assert json.loads((tmp_path / "two" / "config.json").read_text())["demo_viewpoints"] == ["side", "top"]
    result, output = invoke(*common[:-2], "--demo-viewpoints", "all", "--out", str(tmp_path / "none"))
    assert result.exit_code == 2 and "needs --demos" in output


def test_a_start_from_may_show_another_library_of_demonstrations(tiny_library, tmp_path, monkeypatch, capsys):
    """The demonstrations are replayed from the new run's library at its start (the buffer holds
    the policy's own transitions only), so a run started from another may show others, recorded
    in ``started_from``; a source that showed none still refuses (its buffer is another kind)."""
    from dataclasses import replace

    from planners.sac import train_sac
    from planners.sac_runs import RunFolderError
    from tests.test_sac import TINY

    monkeypatch.setenv("LEGIBLE_DATA_DIR", str(tmp_path / "runtime"))
    source = tmp_path / "source" / "seed0"
    train_sac(seed=0, steps=150, out_dir=source, config=replace(TINY, env=ARC, demonstrations=str(tiny_library)),
              progress_bar=False)
    top_only = tmp_path / "top_demos"
    top_only.mkdir()
    top = DemoLibrary.load(tiny_library).get(1)
    top.save(top_only / "top.npz")
    write_index(top_only, [("top.npz", top)])
    capsys.readouterr()
    out = tmp_path / "other" / "seed0"
    train_sac(seed=0, steps=200, out_dir=out, config=replace(TINY, env=ARC, demonstrations=str(top_only)),
              start_from=source, progress_bar=False)
    printed = capsys.readouterr().out
    assert "150 transitions back from" in printed and f"{ARC.max_steps} transitions from 1 of 1 demonstrations" in printed
    record = json.loads((out / "config.json").read_text())
    assert record["demonstrations"] == str(top_only)
    assert record["started_from"]["demonstrations_changed"] == str(tiny_library)
    plain = tmp_path / "plain" / "seed0"
    train_sac(seed=0, steps=100, out_dir=plain, config=replace(TINY, env=ARC), progress_bar=False)
    with pytest.raises(RunFolderError, match="demonstrations"):
        train_sac(seed=0, steps=200, out_dir=tmp_path / "refused", config=replace(TINY, env=ARC,
                  demonstrations=str(top_only)), start_from=plain, progress_bar=False)
    assert not (tmp_path / "refused").exists()
