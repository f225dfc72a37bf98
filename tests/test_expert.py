"""The legible expert: viewpoint-dependent behaviour on the paper's hard case, legibility above
the straight reach, replay in simulation, and the demonstration files."""

import numpy as np
import pytest

from planners.base import make_planner
from planners.expert import ExpertConfig, ExpertReplayPlanner, LegibleOptimizer
from robot.legibility import legibility_score
from robot.scenario import Scenario


@pytest.fixture(scope="module")
def optimizer():
    return LegibleOptimizer()


@pytest.fixture(scope="module")
def hard_plans(optimizer):
    return {view: optimizer.optimise(Scenario.on_the_way(view)) for view in ("side", "top")}


def _height_over_distraction(path, scenario, window=0.03):
    near = np.abs(path[:, 0] - scenario.distraction[0]) < window
    return path[near, 2].max()


def test_side_view_rises_over_top_view_swings_around(hard_plans):
    side, top = hard_plans["side"], hard_plans["top"]
    scenario = Scenario.on_the_way("side")
    assert _height_over_distraction(side.path, scenario) > _height_over_distraction(top.path, scenario) + 0.03
    assert np.abs(top.path[:, 1]).max() > np.abs(side.path[:, 1]).max() + 0.05
    assert np.abs(side.path[:, 1]).max() < 0.01  # sideways motion is invisible from the side: none


def test_plan_reaches_goal_pointing_down_above_table(hard_plans):
    for view, plan in hard_plans.items():
        assert np.linalg.norm(plan.path[-1] - np.asarray(plan.scenario.goal)) < 1e-6
        assert plan.info["ik_error"] < ExpertConfig().ik_tolerance
        assert plan.path[:, 2].min() >= plan.scenario.goal[2] - 1e-6
        far = np.linalg.norm(plan.path[:, :2] - np.asarray(plan.scenario.goal)[:2], axis=1) > 0.05
        assert plan.path[far, 2].min() > 0.02, view


def test_beats_straight_reach_in_own_viewpoint(optimizer):
    straight = make_planner("straight")
    for view in ("side", "top"):
        scenario = Scenario.on_the_way(view)
        ours = legibility_score(optimizer.plan(scenario))
        baseline = legibility_score(straight.plan(scenario))
        assert ours > baseline + 0.05, (view, ours, baseline)


def test_optimiser_is_deterministic(optimizer):
    scenario = Scenario.sample(3)
    a, b = optimizer.optimise(scenario), optimizer.optimise(scenario)
    np.testing.assert_allclose(a.path, b.path)


def test_config_validates():
    with pytest.raises(ValueError, match="trust region"):
        ExpertConfig(max_offset=0)
    with pytest.raises(ValueError, match="timing"):
        ExpertConfig(timing="fast")


def test_replay_in_simulation_falls_back_to_optimizer(tmp_path):
    planner = ExpertReplayPlanner(demos_dir=tmp_path)  # an empty library
    scenario = Scenario.on_the_way("top")
    trajectory = planner.plan(scenario)
    assert trajectory.success
    assert trajectory.metadata["demo_source"] == "optimized-on-demand"
    assert "optimizer" in trajectory.metadata["note"]
    assert trajectory.metadata["control_mode"] == "position"


def test_replay_uses_shipped_demo():
    planner = make_planner("expert")
    assert len(planner.library) == 60
    scenario = planner.library.entries[0]["scenario_obj"]
    trajectory = planner.plan(scenario)
    assert trajectory.metadata["demo_source"] == "recorded"
    assert trajectory.success
