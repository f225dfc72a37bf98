"""A SAC run started from another run's checkpoint (``train_sac(start_from=...)``, ``legible train
sac --start-from``): the source's policy, critics and replay buffer carried over exactly, this
run's learning rate used, the step count and the learning curve going on from the checkpoint, the
source left as it was, and clear refusals where the two runs are not the same training."""

import csv
import hashlib
import json
from dataclasses import replace

import numpy as np
import pytest
from stable_baselines3 import SAC
from typer.testing import CliRunner

from app.cli import app
from planners.replay_store import load_replay_buffer
from planners.sac import SACConfig, train_sac
from planners.sac_runs import RunFolderError
from robot.env import EnvConfig
from robot.reward import RewardConfig

TINY = SACConfig(learning_starts=50, eval_every=50, eval_episodes=2, checkpoint_every=100,
                 batch_size=32, buffer_size=10_000, net_arch=(32, 32))
LOWER = replace(TINY, learning_rate=3e-4)


def _digests(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    """A finished 150-step run: its checkpoint (150 steps, with its buffer) is where the runs below start."""
    out = tmp_path_factory.mktemp("start_from") / "seed0"
    train_sac(seed=0, steps=150, out_dir=out, config=TINY, progress_bar=False)
    return out


ARC_W300 = replace(TINY, env=EnvConfig(reward=RewardConfig(legibility_progress_weight=300.0,
                                                          legibility_progress_rule="arc")))


@pytest.fixture(scope="module")
def arc_source(tmp_path_factory):
    """A finished 150-step run with the progress term (W = 300, ``arc``): the source of the runs
    below that change its reward. Read, never written (the refill case copies it first)."""
    out = tmp_path_factory.mktemp("arc_source") / "seed0"
    train_sac(seed=0, steps=150, out_dir=out, config=ARC_W300, progress_bar=False)
    return out


def test_a_run_started_from_a_checkpoint_goes_on_from_it_with_its_own_learning_rate(source, tmp_path, capsys):
    before = _digests(source)
    out = tmp_path / "lower-lr" / "seed0"
    train_sac(seed=0, steps=250, out_dir=out, config=LOWER, start_from=source, progress_bar=False)
    printed = capsys.readouterr().out
    assert f"starting seed 0 from {source} at 150 steps; 100 to go" in printed
    assert f"150 transitions back from {source / 'replay_buffer.npz'}" in printed  # no refill

    assert _digests(source) == before  # the source run is read, never written
    model = SAC.load(out / "checkpoint.zip", device="cpu")
    assert model.num_timesteps == 250
    assert model.learning_rate == pytest.approx(3e-4)
    assert model.actor.optimizer.param_groups[0]["lr"] == pytest.approx(3e-4)
    assert model.critic.optimizer.param_groups[0]["lr"] == pytest.approx(3e-4)
    load_replay_buffer(model.replay_buffer, out / "replay_buffer.npz")
    assert model.replay_buffer.size() == 250  # the source's 150 and this run's 100: none lost or doubled

    source_rows = list(csv.DictReader((source / "curve.csv").open()))
    rows = list(csv.DictReader((out / "curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [50, 100, 150, 200, 250]
    assert rows[:3] == source_rows  # the source's curve up to its checkpoint, then this run's own
    assert float(rows[3]["wall_minutes"]) >= float(rows[2]["wall_minutes"])
    record = json.loads((out / "config.json").read_text())
    assert record["learning_rate"] == pytest.approx(3e-4)
    assert record["started_from"] == {"folder": str(source), "timesteps": 150}

    # It is a run of its own now: a resume continues its checkpoint and keeps the record.
    train_sac(seed=0, steps=300, out_dir=out, resume=True, config=LOWER, progress_bar=False)
    assert SAC.load(out / "checkpoint.zip", device="cpu").num_timesteps == 300
    assert json.loads((out / "config.json").read_text())["started_from"] == {"folder": str(source), "timesteps": 150}


def test_the_started_run_begins_with_the_sources_networks(source, tmp_path):
    """Zero further steps: the checkpoint written is the source's policy and critics."""
    import torch

    out = tmp_path / "copy" / "seed0"
    train_sac(seed=0, steps=150, out_dir=out, config=LOWER, start_from=source, progress_bar=False)
    theirs = SAC.load(source / "checkpoint.zip", device="cpu").policy.state_dict()
    ours = SAC.load(out / "checkpoint.zip", device="cpu").policy.state_dict()
    assert theirs.keys() == ours.keys()
    assert all(torch.equal(theirs[k], ours[k]) for k in theirs)


def test_a_run_started_from_a_checkpoint_may_take_a_longer_discount(source, tmp_path):
    """The critics bootstrap with the new gamma from the first update; the env (whose uncapped
    goal term ignores the shaping discount the CLI sets from gamma) counts as the same."""
    out = tmp_path / "gamma" / "seed0"
    longer = replace(LOWER, gamma=0.99, env=EnvConfig(reward=RewardConfig(shaping_discount=0.99)))
    train_sac(seed=0, steps=200, out_dir=out, config=longer, start_from=source, progress_bar=False)
    model = SAC.load(out / "checkpoint.zip", device="cpu")
    assert model.gamma == pytest.approx(0.99) and model.num_timesteps == 200
    record = json.loads((out / "config.json").read_text())
    assert record["gamma"] == pytest.approx(0.99) and record["started_from"]["timesteps"] == 150


def test_a_new_discount_is_refused_where_the_reward_itself_discounts(tmp_path):
    """The capped goal term's shaping is discounted with the learner's gamma: the buffered rewards
    would belong to another reward."""
    capped = replace(TINY, gamma=0.95, env=EnvConfig(reward=RewardConfig(goal_distance_cap=0.02,
                                                                          shaping_discount=0.95)))
    source = tmp_path / "capped" / "seed0"
    train_sac(seed=0, steps=100, out_dir=source, config=capped, progress_bar=False)
    longer = replace(capped, gamma=0.99, env=EnvConfig(reward=RewardConfig(goal_distance_cap=0.02,
                                                                            shaping_discount=0.99)))
    out = tmp_path / "longer" / "seed0"
    with pytest.raises(RunFolderError, match="cannot change gamma"):
        train_sac(seed=0, steps=200, out_dir=out, config=longer, start_from=source, progress_bar=False)
    assert not out.exists()


@pytest.mark.parametrize("change, differs", [
    ({"batch_size": 64}, "batch_size"),
    ({"net_arch": (64, 64)}, "net_arch"),
    ({"env": EnvConfig(reward=RewardConfig(legibility_rationality=10.0))}, "reward.legibility_rationality"),
])
def test_a_start_from_another_training_is_refused_before_anything_is_written(source, tmp_path, change, differs):
    out = tmp_path / "other" / "seed0"
    with pytest.raises(RunFolderError, match=f"{differs}.*a run started from it keeps all but learning_rate, gamma"):
        train_sac(seed=0, steps=200, out_dir=out, config=replace(LOWER, **change), start_from=source,
                  progress_bar=False)
    assert not out.exists()


def test_a_start_from_without_the_sources_buffer_refills_and_keeps_only_the_checkpoints_curve(source, tmp_path,
                                                                                             capsys):
    """The refill's steps count on top of the checkpoint's: the curve keeps the source's rows up
    to the checkpoint only, and ``started_from`` names the checkpoint's step."""
    import shutil

    bare = tmp_path / "bare" / "seed0"
    shutil.copytree(source, bare)
    (bare / "replay_buffer.npz").unlink()
    with (bare / "curve.csv").open("a") as f:  # a row the source wrote after its checkpoint (then stopped)
        f.write("200,9.0,1.0,1.0,1.0,0.0,1.0,1.0,,,\n")
    out = tmp_path / "from-bare" / "seed0"
    train_sac(seed=0, steps=300, out_dir=out, config=replace(LOWER, resume_refill=50), start_from=bare,
              progress_bar=False)
    printed = capsys.readouterr().out
    assert f"starting seed 0 from {bare} at 150 steps; 100 to go after 50 refilled" in printed
    rows = [int(r["timesteps"]) for r in csv.DictReader((out / "curve.csv").open())]
    assert rows == [50, 100, 150, 250, 300]  # not the source's 200, which came after its checkpoint
    assert json.loads((out / "config.json").read_text())["started_from"]["timesteps"] == 150


def test_a_start_from_replaces_what_the_output_folder_held_and_checkpoints_at_once(source, tmp_path, monkeypatch):
    """The new run's folder may hold an older run of the same env: none of its files survive, and
    the started run has a checkpoint of its own before its first update, so that an interrupted
    start resumes from the source's networks."""
    out = tmp_path / "reused" / "seed0"
    train_sac(seed=1, steps=200, out_dir=out, config=LOWER, progress_bar=False)

    def interrupted(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(SAC, "learn", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train_sac(seed=0, steps=300, out_dir=out, config=LOWER, start_from=source, progress_bar=False)
    monkeypatch.undo()
    assert not (out / "policy.zip").exists() and not (out / "best.json").exists()
    assert SAC.load(out / "checkpoint.zip", device="cpu").num_timesteps == 150
    assert [int(r["timesteps"]) for r in csv.DictReader((out / "curve.csv").open())] == [50, 100, 150]
    train_sac(seed=0, steps=250, out_dir=out, resume=True, config=LOWER, progress_bar=False)
    assert SAC.load(out / "checkpoint.zip", device="cpu").num_timesteps == 250


def test_start_from_refuses_a_folder_without_checkpoint_itself_and_resume(source, tmp_path):
    with pytest.raises(RunFolderError, match="no checkpoint to start from"):
        train_sac(seed=0, steps=200, out_dir=tmp_path / "a", config=LOWER, start_from=tmp_path / "empty",
                  progress_bar=False)
    with pytest.raises(RunFolderError, match="is the output folder itself"):
        train_sac(seed=0, steps=200, out_dir=source, config=TINY, start_from=source, progress_bar=False)
    with pytest.raises(RunFolderError, match="give one of them"):
        train_sac(seed=0, steps=200, out_dir=tmp_path / "b", resume=True, config=LOWER, start_from=source,
                  progress_bar=False)
    with pytest.raises(RunFolderError, match="needs --out"):
        train_sac(seed=0, steps=200, config=LOWER, start_from=source, progress_bar=False)
    unrecorded = tmp_path / "unrecorded"
    unrecorded.mkdir()
    (unrecorded / "checkpoint.zip").write_bytes((source / "checkpoint.zip").read_bytes())
    with pytest.raises(RunFolderError, match="no readable config.json"):
        train_sac(seed=0, steps=200, out_dir=tmp_path / "c", config=LOWER, start_from=unrecorded, progress_bar=False)
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "config.json").write_text((source / "config.json").read_text())
    (corrupt / "checkpoint.zip").write_bytes(b"not a zip")
    with pytest.raises(RunFolderError, match="cannot load"):
        train_sac(seed=0, steps=200, out_dir=tmp_path / "d", config=LOWER, start_from=corrupt, progress_bar=False)


def test_the_cli_explains_a_refused_start_from(tmp_path):
    result = CliRunner().invoke(app, ["train", "sac", "--start-from", str(tmp_path / "nothing"),
                                      "--out", str(tmp_path / "run"), "--steps", "100"])
    assert result.exit_code != 0
    assert "no checkpoint to start from" in " ".join(result.output.split())


def test_a_start_from_may_change_the_progress_rule_and_pays_the_sources_transitions_again_under_it(arc_source, tmp_path,
                                                                                                 capsys):
    """How the progress term measures progress (``START_FROM_REWARD_FIELDS``) may change: the
    source's buffered transitions are kept and their rewards paid again under the new rule
    (``planners.reward_relabel``), and ``config.json`` records what changed; without a source
    buffer the refill is under the new reward. The observer's rationality may not change (the test above)."""
    import shutil

    from planners.reward_relabel import relabel_rewards

    arc, source = ARC_W300, arc_source
    before = _digests(source)
    approach = replace(arc, resume_refill=50,
                       env=EnvConfig(reward=RewardConfig(legibility_progress_weight=300.0,
                                                         legibility_progress_rule="arc-approach")))
    out = tmp_path / "approach" / "seed0"
    train_sac(seed=0, steps=250, out_dir=out, config=approach, start_from=source, progress_bar=False)
    printed = capsys.readouterr().out
    assert "reward.legibility_progress_rule differs" in printed and "paid again under this run's" in printed
    assert f"starting seed 0 from {source} at 150 steps; 100 to go" in printed
    assert _digests(source) == before
    source_buffer = SAC.load(source / "checkpoint.zip", device="cpu").replay_buffer
    load_replay_buffer(source_buffer, source / "replay_buffer.npz")
    model = SAC.load(out / "checkpoint.zip", device="cpu")
    load_replay_buffer(model.replay_buffer, out / "replay_buffer.npz")
    assert model.replay_buffer.size() == 250  # the source's 150 and this run's 100
    kept = slice(0, source_buffer.size())
    assert np.array_equal(model.replay_buffer.observations[kept], source_buffer.observations[kept])
    expected = relabel_rewards(source_buffer.observations[kept], source_buffer.next_observations[kept],
                               source_buffer.rewards[kept], source_buffer.dones[kept], arc.env, approach.env)
    assert np.array_equal(model.replay_buffer.rewards[kept], expected.rewards)
    record = json.loads((out / "config.json").read_text())
    assert record["started_from"] == {"folder": str(source), "timesteps": 150,
                                      "reward_changed": ["reward.legibility_progress_rule"]}
    assert record["env"]["reward"]["legibility_progress_rule"] == "arc-approach"
    train_sac(seed=0, steps=300, out_dir=out, resume=True, config=approach, progress_bar=False)  # resumes on its own
    assert SAC.load(out / "checkpoint.zip", device="cpu").num_timesteps == 300

    bare = tmp_path / "bare" / "seed0"  # a source without its buffer: refilled under the new reward
    shutil.copytree(source, bare)
    (bare / "replay_buffer.npz").unlink()
    refilled = tmp_path / "refilled" / "seed0"
    train_sac(seed=0, steps=300, out_dir=refilled, config=approach, start_from=bare, progress_bar=False)
    printed = capsys.readouterr().out
    assert "100 to go after 50 refilled" in printed and "paid again" not in printed


def test_a_start_from_may_draw_some_scenes_more_often_and_keeps_the_sources_rewards(source, tmp_path, capsys):
    """``START_FROM_SAMPLING_FIELDS``: the focus changes which scenes are drawn, not what a
    transition is paid, so the source's buffer is taken as it is (nothing relabelled) and
    ``config.json`` records the new sampling."""
    from robot.scenario import ScenarioSampling

    focused = replace(TINY, env=EnvConfig(sampling=ScenarioSampling(focus_fraction=0.5, focus_goal_x=(0.25, 0.4))))
    out = tmp_path / "focused" / "seed0"
    train_sac(seed=0, steps=200, out_dir=out, config=focused, start_from=source, progress_bar=False)
    printed = capsys.readouterr().out
    assert f"starting seed 0 from {source} at 150 steps; 50 to go" in printed and "paid again" not in printed
    record = json.loads((out / "config.json").read_text())
    assert record["env"]["sampling"]["focus_fraction"] == 0.5
    assert "reward_changed" not in record["started_from"]
    source_buffer = SAC.load(source / "checkpoint.zip", device="cpu").replay_buffer
    load_replay_buffer(source_buffer, source / "replay_buffer.npz")
    model = SAC.load(out / "checkpoint.zip", device="cpu")
    load_replay_buffer(model.replay_buffer, out / "replay_buffer.npz")
    kept = slice(0, source_buffer.size())
    assert np.array_equal(model.replay_buffer.rewards[kept], source_buffer.rewards[kept])
    train_sac(seed=0, steps=250, out_dir=out, resume=True, config=focused, progress_bar=False)  # resumes on its own


def test_a_start_from_may_weigh_the_progress_term_more_and_pays_the_sources_transitions_again(arc_source, tmp_path,
                                                                                            capsys):
    """The progress term's weight W is a ``START_FROM_REWARD_FIELDS`` field: a second stage at
    W = 450 from a W = 300 run keeps the source's transitions, their rewards paid again at the new
    weight (the progress term's share grows by half; the rest of the reward as it was)."""
    from planners.reward_relabel import relabel_rewards

    w300, source = ARC_W300, arc_source
    w450 = replace(w300, env=EnvConfig(reward=replace(w300.env.reward, legibility_progress_weight=450.0)))
    out = tmp_path / "w450" / "seed0"
    train_sac(seed=0, steps=200, out_dir=out, config=w450, start_from=source, progress_bar=False)
    printed = capsys.readouterr().out
    assert "reward.legibility_progress_weight differs" in printed and "paid again under this run's" in printed
    record = json.loads((out / "config.json").read_text())
    assert record["started_from"]["reward_changed"] == ["reward.legibility_progress_weight"]
    assert record["env"]["reward"]["legibility_progress_weight"] == 450.0
    source_buffer = SAC.load(source / "checkpoint.zip", device="cpu").replay_buffer
    load_replay_buffer(source_buffer, source / "replay_buffer.npz")
    model = SAC.load(out / "checkpoint.zip", device="cpu")
    load_replay_buffer(model.replay_buffer, out / "replay_buffer.npz")
    kept = slice(0, source_buffer.size())
    expected = relabel_rewards(source_buffer.observations[kept], source_buffer.next_observations[kept],
                               source_buffer.rewards[kept], source_buffer.dones[kept], w300.env, w450.env)
    assert np.array_equal(model.replay_buffer.rewards[kept], expected.rewards)
    eq1 = relabel_rewards(source_buffer.observations[kept], source_buffer.next_observations[kept],
                          source_buffer.rewards[kept], source_buffer.dones[kept], w300.env, EnvConfig())
    # r(450) - r(Eq. 1) = 1.5 (r(300) - r(Eq. 1)): only the progress term was scaled
    paid_300 = source_buffer.rewards[kept].astype(float)
    assert np.allclose(expected.rewards - eq1.rewards, 1.5 * (paid_300 - eq1.rewards), atol=2e-3)
    assert np.abs(expected.rewards - paid_300).max() > 0.01  # the term paid something on these transitions
