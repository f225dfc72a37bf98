"""Each shipped SAC planner names the command that trains its policy (``train_hint``: the CLI's
missing-policy message and the README quote it). Run through the real ``legible train sac``
parser, that command must train on the env, learner settings and folder its shipped run records,
or a newcomer who follows it retrains something else (or is refused the folder)."""

import shlex

import pytest
from typer.testing import CliRunner

import planners.sac
from app.cli import app
from planners.registry import PLANNER_NAMES, planner_class
from planners.sac import SACPlanner
from planners.sac_runs import TRAINING_KEYS, default_run_dir, recorded_env, recorded_settings, run_differences
from robot.paths import shipped_root

SAC_PLANNERS = [name for name in PLANNER_NAMES
                if issubclass(planner_class(name), SACPlanner) and not name.startswith("rlmix")]


def trained_by(hint: str, monkeypatch) -> dict:
    """What ``hint`` would train, caught at ``train_sac`` (nothing is trained)."""
    words = shlex.split(hint)
    assert words[:3] == ["legible", "train", "sac"], hint
    caught: dict = {}

    def train_sac(seed, out_dir, resume, config, start_from, **kwargs):
        caught.update(seed=seed, out_dir=out_dir, config=config, steps=kwargs.get("steps"))
        return out_dir

    monkeypatch.setattr(planners.sac, "train_sac", train_sac)
    result = CliRunner().invoke(app, words[1:])
    assert result.exit_code == 0, (hint, result.output)
    return caught


@pytest.mark.parametrize("name", SAC_PLANNERS)
def test_each_sac_planners_train_hint_retrains_its_shipped_run(name, monkeypatch):
    planner = planner_class(name)
    run = planner.default_policy.parent
    if recorded_env(run) is None:
        pytest.skip(f"{run} records no run (nothing shipped to compare the hint with)")
    monkeypatch.chdir(shipped_root())  # a hint's --out is relative to the repository, as the README runs it
    caught = trained_by(planner.train_hint, monkeypatch)
    config, recorded = caught["config"], recorded_settings(run)
    folder = caught["out_dir"] or default_run_dir(config.env, caught["seed"], demos=bool(config.demonstrations))
    assert folder.resolve() == run.resolve(), (name, planner.train_hint)
    differing = run_differences(config.env, run, {key: getattr(config, key) for key in TRAINING_KEYS})
    assert differing == [], (name, planner.train_hint, differing)
    assert caught["seed"] == recorded.get("seed", 0) == 0, (name, planner.train_hint)
    # what shapes the run's curve and its stopping point, where the hint names it
    for key in ("eval_every", "eval_episodes"):
        if key in recorded:
            assert getattr(config, key) == recorded[key], (name, key, planner.train_hint)
    if caught["steps"] is not None:
        assert caught["steps"] == recorded["steps"], (name, planner.train_hint)


def test_the_continuous_legible_planner_runs_the_w150_continuous_run():
    """``sac-continuous-legible`` is the continuous-view policy with the progress term (W = 150, the
    arc rule) and every library demonstration, not Eq. 1's ``sac-continuous``."""
    legible, eq1 = planner_class("sac-continuous-legible"), planner_class("sac-continuous")
    env = recorded_env(legible.default_policy.parent)
    assert env is not None and env.sampling.viewpoint_range is not None
    assert env.reward.legibility_progress_weight == 150.0 and env.reward.legibility_progress_rule == "arc"
    assert recorded_env(eq1.default_policy.parent).reward.legibility_progress_weight == 0.0
    assert legible.default_policy != eq1.default_policy
