"""DAgger for BC (planners.bc_dagger): the expert's labels, and rounds that add the policy's own states."""

import numpy as np
import pytest

from planners.bc import BCConfig, BCModel, train_bc
from planners.bc_dagger import expert_labels
from planners.demos import DemoLibrary


@pytest.fixture(scope="module")
def demo():
    return DemoLibrary.load().get(4)


def test_a_state_on_the_demonstration_is_labelled_with_its_bc_target(demo):
    visited = demo.joints[[0, 100, 400]]
    np.testing.assert_array_equal(expert_labels(demo, visited, 20), demo.joints[[20, 120, 420]])
    # at the end the demonstration rests on the goal: so does the label
    np.testing.assert_array_equal(expert_labels(demo, demo.joints[-3:], 20), np.repeat(demo.joints[-1:], 3, axis=0))


def test_a_state_off_the_demonstration_is_steered_back_onto_it(demo):
    """Off the path the label is the demonstration's state one period after the nearest one, so
    the labelled step points back to the path (it is closer to the path than the state is)."""
    rng = np.random.default_rng(0)
    on_path = demo.joints[np.arange(0, 900, 60)]
    off_path = on_path + rng.normal(0.0, 0.05, on_path.shape)
    labels = expert_labels(demo, off_path, 20)
    distance_to_path = np.array([np.linalg.norm(demo.joints - q, axis=1).min() for q in off_path])
    label_to_path = np.array([np.linalg.norm(demo.joints - q, axis=1).min() for q in labels])
    assert np.all(label_to_path < 1e-9) and np.all(distance_to_path > 0.01)


def test_dagger_rounds_add_the_policys_own_states_and_are_recorded(tmp_path):
    library = DemoLibrary.load()
    demos = [library.get(i) for i in (2, 33)]
    config = BCConfig(epochs=3, noise_copies=1, dagger_rounds=2)
    model = train_bc(demos, config, out_dir=tmp_path, progress=False)
    plain = train_bc(demos, BCConfig(epochs=3, noise_copies=1), out_dir=None, progress=False)
    history = model.summary["dagger"]
    assert [h["round"] for h in history] == [1, 2]
    per_round = 2 * 50  # two scenes, one state per 80 ms prediction over the 4 s episode
    assert history[0]["pairs"] == plain.summary["samples"] + per_round
    assert history[1]["pairs"] == plain.summary["samples"] + 2 * per_round == model.summary["samples"]
    assert 0.0 <= model.summary["training_scene_success"] <= 1.0
    loaded = BCModel.load(tmp_path)
    assert loaded.config == config and loaded.summary["dagger"] == history
