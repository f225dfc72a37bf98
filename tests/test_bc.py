"""Behaviour cloning: dataset, training, save/load with clear errors, closed-loop rollout."""

import json

import numpy as np
import pytest
import torch

from planners.bc import (
    CONFIG_FILE,
    FEATURES,
    GOAL_RELATIVE_FEATURES,
    POLICY_FILE,
    BCArtefactError,
    BCConfig,
    BCModel,
    BCPlanner,
    build_dataset,
    feature_names,
    tool_tips,
    train_bc,
)
from planners.demo_set import DEFAULT_VIEWS_DEMOS_DIR
from planners.demos import DemoLibrary
from robot.scenario import Scenario


@pytest.fixture(scope="module")
def few_demos():
    library = DemoLibrary.load()
    return [library.get(i) for i in (0, 5, 30, 35)]


@pytest.fixture(scope="module")
def small_model(few_demos, tmp_path_factory):
    out = tmp_path_factory.mktemp("bc")
    return train_bc(few_demos, BCConfig(epochs=5, noise_copies=1), out_dir=out, progress=False), out


def test_dataset_downsamples_by_twenty(few_demos):
    x, y = build_dataset(few_demos, BCConfig(state_noise=0.0, goal_relative=False))
    per_demo = len(few_demos[0].joints[::20]) - 1
    assert x.shape == (4 * per_demo, len(FEATURES)) == (4 * per_demo, 15)  # Table II's inputs
    assert y.shape == (4 * per_demo, 6)
    np.testing.assert_allclose(x[0, 6:12], few_demos[0].joints[0])
    np.testing.assert_allclose(y[0], few_demos[0].joints[20])
    np.testing.assert_allclose(x[0, 12:15], few_demos[0].scenario.viewpoint.encoding(), atol=1e-6)


def test_goal_relative_inputs_are_the_envs_goal_and_distraction_seen_from_the_tool_tip(few_demos):
    """The six extra inputs are the env's own observation entries 25-30 (goal - tip, distraction
    - tip) at the same joint state, so what BC trains on is what it sees in the rollout."""
    from dataclasses import replace

    from robot.env import EnvConfig, LegibleReachEnv

    config = BCConfig(state_noise=0.0)
    assert config.goal_relative and feature_names(config) == (*FEATURES, *GOAL_RELATIVE_FEATURES)
    demo = few_demos[2]
    x, _ = build_dataset([demo], config)
    assert x.shape[1] == 21
    env = LegibleReachEnv(replace(EnvConfig(), control_mode="position"))
    for row in (0, 20, len(x) - 1):
        obs, _ = env.reset(options={"scenario": demo.scenario, "qpos": x[row, 6:12]})
        np.testing.assert_allclose(x[row, 15:21], obs[25:31], atol=1e-6)
    np.testing.assert_allclose(tool_tips(demo.joints[-1])[0], demo.scenario.goal, atol=0.02)


def test_train_save_load_rollout(small_model, few_demos):
    model, out = small_model
    assert (out / POLICY_FILE).exists() and (out / CONFIG_FILE).exists()
    loaded = BCModel.load(out)
    x, _ = build_dataset(few_demos, BCConfig(state_noise=0.0))
    np.testing.assert_allclose(loaded.predict(x[:10]), model.predict(x[:10]), atol=1e-6)
    trajectory = BCPlanner(model_dir=out).plan(few_demos[0].scenario)
    assert trajectory.planner == "bc" and len(trajectory) >= 2
    assert trajectory.metadata["control_mode"] == "position"
    assert trajectory.metadata["steps_per_prediction"] == 2


def test_training_is_deterministic(few_demos):
    config = BCConfig(epochs=3)
    a = train_bc(few_demos[:2], config, out_dir=None, progress=False)
    b = train_bc(few_demos[:2], config, out_dir=None, progress=False)
    for pa, pb in zip(a.net.parameters(), b.net.parameters(), strict=True):
        assert torch.equal(pa, pb)


def test_missing_and_corrupt_artefacts_say_how_to_regenerate(small_model, tmp_path):
    with pytest.raises(BCArtefactError, match="policy.pt, config.json missing.*legible train bc"):
        BCModel.load(tmp_path)
    _, out = small_model
    (tmp_path / CONFIG_FILE).write_text((out / CONFIG_FILE).read_text())
    (tmp_path / POLICY_FILE).write_bytes(b"not a torch file")
    with pytest.raises(BCArtefactError, match="policy.pt is corrupt.*legible train bc"):
        BCModel.load(tmp_path)
    (tmp_path / POLICY_FILE).write_bytes((out / POLICY_FILE).read_bytes())
    meta = json.loads((out / CONFIG_FILE).read_text())
    meta["config"]["hidden"] = [7]
    (tmp_path / CONFIG_FILE).write_text(json.dumps(meta))
    with pytest.raises(BCArtefactError, match="does not match"):
        BCModel.load(tmp_path)
    (tmp_path / CONFIG_FILE).write_text("{")
    with pytest.raises(BCArtefactError, match="config.json is corrupt"):
        BCModel.load(tmp_path)


def test_shipped_model_has_table_ii_settings_and_reaches():
    model = BCModel.load()
    c = model.config
    assert (c.hidden, c.activation, c.epochs, c.batch_size, c.learning_rate, c.downsample) == \
        ((40, 40), "tanh", 1000, 1708, 1e-3, 20)
    assert c == BCConfig()  # the shipped model is the documented default recipe
    assert model.summary["demos"] == 60 + len(DemoLibrary.load(DEFAULT_VIEWS_DEMOS_DIR))
    library = DemoLibrary.load()
    trajectory = BCPlanner(model=model).plan(library.get(0).scenario)  # a training scene
    assert trajectory.metadata["reached_10cm"]


def test_config_validation():
    with pytest.raises(ValueError, match="activation"):
        BCConfig(activation="sigmoid")
    with pytest.raises(ValueError, match="learning_rate"):
        BCConfig(learning_rate=0)


def test_scenario_features_follow_viewpoint():
    from planners.bc import features

    side = features(Scenario.on_the_way("side"), np.zeros(6))
    top = features(Scenario.on_the_way("top"), np.zeros(6))
    assert side.shape == (1, 21) and not np.allclose(side[0, 12:15], top[0, 12:15])


@pytest.mark.slow
def test_the_shipped_model_reaches_the_goal_as_the_readme_states():
    """README (BC, held-out seeds 10000+): within 2 cm and within 10 cm in every one of the first
    20 scenes of side, top and the four unseen viewpoints (100 each: 98-100%). The model before
    the goal-relative inputs and the demonstrations beyond side and top reached 45% / 85% (side /
    top) and 10%, 45%, 5% and 60% on the unseen viewpoints."""
    from planners.demo_set import UNSEEN_VIEWPOINTS
    from planners.evaluate import EvaluationConfig, evaluate

    views = ("side", "top", *UNSEEN_VIEWPOINTS)
    result = evaluate(EvaluationConfig(episodes=20, planners=("bc",), viewpoints=views), progress=False)
    summary = {row["viewpoint"]: row for row in result.summary}
    assert set(summary) == set(views)
    for view in views:
        assert (view, summary[view]["success_rate"], summary[view]["success_rate_10cm"]) == (view, 1.0, 1.0)


def test_a_model_saved_before_goal_relative_inputs_loads_with_table_ii_inputs(few_demos, tmp_path):
    """config.json files written before ``goal_relative`` existed name no such field: their
    models have the 15 inputs of Table II and must load as such."""
    model = train_bc(few_demos[:1], BCConfig(epochs=2, goal_relative=False, noise_copies=1), out_dir=tmp_path,
                     progress=False)
    meta = json.loads((tmp_path / CONFIG_FILE).read_text())
    del meta["config"]["goal_relative"], meta["config"]["dagger_rounds"]
    (tmp_path / CONFIG_FILE).write_text(json.dumps(meta))
    loaded = BCModel.load(tmp_path)
    assert not loaded.config.goal_relative and loaded.x_mean.shape == (15,)
    q = few_demos[0].joints[0]
    np.testing.assert_allclose(loaded.next_joints(few_demos[0].scenario, q), model.next_joints(few_demos[0].scenario, q))
