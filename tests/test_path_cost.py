"""The cost per metre of the tool tip's path (``RewardConfig.path_length_weight``): off by default,
an episode's sum is the weight times the path's length whatever its speed, and it leaves the
``"arc"`` rule's progress term as it was."""

import json
from dataclasses import asdict

import numpy as np
import pytest
from typer.testing import CliRunner

from app.cli import app
from planners.sac_runs import default_run_dir, describe_training, run_kind
from robot.env import EnvConfig, LegibleReachEnv
from robot.files import jsonable
from robot.reward import RewardConfig, reward_from_quantities

ARC = {"legibility_progress_weight": 150.0, "legibility_progress_rule": "arc"}


def test_the_path_term_by_hand():
    terms = reward_from_quantities(0.3, 0.5, 0.0, 0.1, RewardConfig(path_length_weight=15.0), step_travel=0.01)
    assert terms["reward_path"] == pytest.approx(-0.15)
    assert terms["reward"] == pytest.approx(terms["reward_goal"] + terms["reward_path"])
    assert "reward_path" not in reward_from_quantities(0.3, 0.5, 0.0, 0.1, RewardConfig(), step_travel=0.01)
    with pytest.raises(ValueError, match="distance the tool tip moved"):
        reward_from_quantities(0.3, 0.5, 0.0, 0.1, RewardConfig(path_length_weight=15.0))
    with pytest.raises(ValueError, match="path_length_weight"):
        RewardConfig(path_length_weight=-1.0)


def _episode(config: RewardConfig, seed: int = 5):
    """Random torques from one start; per step the info and the tool tip after the step."""
    env = LegibleReachEnv(EnvConfig(reward=config))
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    tips, infos = [env.tool_tip()[0].copy()], []
    for _ in range(env.config.max_steps):
        *_, info = env.step(rng.uniform(-1, 1, 6))
        tips.append(env.tool_tip()[0].copy())
        infos.append(info)
    return np.array(tips), infos


def test_an_episode_pays_the_weight_times_its_path_length_and_nothing_else_changes():
    tips, charged = _episode(RewardConfig(path_length_weight=15.0, **ARC))
    _, free = _episode(RewardConfig(**ARC))
    length = float(np.linalg.norm(np.diff(tips, axis=0), axis=1).sum())
    assert length > 0.2  # random torques move the arm
    assert sum(info["reward_path"] for info in charged) == pytest.approx(-15.0 * length)
    for with_cost, without in zip(charged, free, strict=True):
        assert with_cost["reward"] == pytest.approx(without["reward"] + with_cost["reward_path"])
        # the arc rule measures the same travelled path as before the path term existed
        assert with_cost["reward_legibility_progress"] == pytest.approx(without["reward_legibility_progress"])
    assert all("reward_path" not in info for info in free)


def test_runs_with_the_path_cost_have_their_own_folder_and_say_so():
    env = EnvConfig(reward=RewardConfig(goal_distance_cap=0.02, shaping_discount=0.99, path_length_weight=15.0, **ARC))
    assert run_kind(env) == "legible-progress-arc-goal-cap-path"
    assert default_run_dir(env, 0, demos=True).parts[-2:] == ("sac-legible-arc-capped-path-demos", "seed0")
    assert "path cost 15/m" in describe_training(env)
    # A config.json written before the option existed reads back with the term off.
    recorded = json.loads(json.dumps(jsonable(asdict(EnvConfig()))))
    del recorded["reward"]["path_length_weight"]
    assert EnvConfig.from_dict(recorded).reward.path_length_weight == 0.0


def test_train_sac_cli_takes_the_path_weight(tmp_path):
    out = tmp_path / "run"
    result = CliRunner().invoke(app, ["train", "sac", "--steps", "300", "--eval-every", "150", "--eval-episodes", "2",
                                      "--path-length-weight", "15", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert json.loads((out / "config.json").read_text())["env"]["reward"]["path_length_weight"] == 15.0
    bad = CliRunner().invoke(app, ["train", "sac", "--steps", "10", "--path-length-weight", "-1",
                                   "--out", str(tmp_path / "b")])
    assert bad.exit_code == 2 and "path_length_weight" in bad.output
