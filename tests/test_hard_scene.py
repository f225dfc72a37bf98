"""The hard-scene measures (planners/hard_scene.py) on hand-made paths and on the real planners."""

from __future__ import annotations

import numpy as np
import pytest

from planners.hard_scene import hard_scene_rows, passing_metrics
from robot.scenario import Scenario
from robot.trajectory import Trajectory


def _path(tips: np.ndarray, scenario: Scenario) -> Trajectory:
    n = len(tips)
    return Trajectory(np.arange(n) * 0.04, np.zeros((n, 6)), tips, np.tile([1.0, 0, 0, 0], (n, 1)), scenario,
                      "hand", True)


def test_an_arc_over_the_distraction_measured_by_hand():
    scenario = Scenario.on_the_way("side")  # goal (0.6, 0, 0.01), distraction (0.4, 0, 0.01)
    # The tip starts at x = 0.2 (y 0) and passes x = 0.4 between samples: 0.39 at z 0.30, 0.42 at z 0.36.
    x = np.array([0.2, 0.3, 0.39, 0.42, 0.5, 0.6])
    y = np.array([0.0, 0.02, 0.03, 0.025, 0.01, 0.0])
    z = np.array([0.25, 0.28, 0.30, 0.36, 0.2, 0.01])
    metrics = passing_metrics(_path(np.column_stack([x, y, z]), scenario))
    assert metrics["height_at_distraction"] == pytest.approx(0.30 + (0.01 / 0.03) * 0.06, abs=1e-9)  # 0.32
    assert metrics["peak_height"] == pytest.approx(0.36)
    assert metrics["sideways_swing"] == pytest.approx(0.03, abs=1e-9)
    assert metrics["sideways_signed"] == pytest.approx(0.03, abs=1e-9)  # to the left of the line: +y here
    y[1:-1] *= -1
    assert passing_metrics(_path(np.column_stack([x, y, z]), scenario))["sideways_signed"] == pytest.approx(-0.03)


def test_measures_stop_at_the_first_arrival():
    scenario = Scenario.on_the_way("top")
    x = np.concatenate([np.linspace(0.2, 0.6, 21), np.full(5, 0.6)])
    tips = np.column_stack([x, np.zeros_like(x), np.full_like(x, 0.01)])
    tips[21:, 1] = 0.2  # wandering off after the arrival does not count
    assert passing_metrics(_path(tips, scenario))["sideways_swing"] == pytest.approx(0.0)


def test_the_scenes_beside_the_hard_one_move_the_distraction_sideways_only():
    hard = Scenario.on_the_way("top")
    beside = Scenario.on_the_way("top", offset=0.02)
    assert beside.distraction == (0.4, 0.02, 0.01) and beside.goal == hard.goal == (0.6, 0.0, 0.01)
    assert Scenario.on_the_way("top", offset=0.0) == hard == hard.mirrored()  # the hard scene is its own mirror
    assert Scenario.on_the_way("top", offset=0.02).mirrored() == Scenario.on_the_way("top", offset=-0.02)


def test_each_offset_is_a_row_with_the_legibility_of_the_path():
    """The straight reach on the hard scene and beside it: the same path, its rows per offset, and
    more legible the farther the distraction lies off it."""
    from planners.base import make_planner

    straight = make_planner("straight")
    rows = hard_scene_rows({"straight": straight}, straight, ("top",), offsets=(0.0, 0.02, 0.05))
    assert [r["distraction_offset"] for r in rows] == [0.0, 0.02, 0.05]
    legibility = [r["legibility_to_goal_equal"] for r in rows]
    assert 0 < legibility[0] < legibility[1] < legibility[2] < 1
    assert all(r["sideways_swing"] == pytest.approx(0.0, abs=1e-6) for r in rows)
    # the legibility is taken under the evaluation's own equal timing (legible evaluate --arrival-time)
    from planners.evaluate import EvaluationConfig, equal_timing_legibility

    later = EvaluationConfig(equal_arrival_time=3.0)
    (at_3s,) = hard_scene_rows({"straight": straight}, straight, ("top",), config=later)
    hard = Scenario.on_the_way("top")
    assert at_3s["legibility_to_goal_equal"] == equal_timing_legibility(
        straight.plan(hard), hard.viewpoint, later)["legibility_to_goal_equal"] != legibility[0]


@pytest.mark.slow
def test_a_policy_that_does_not_swing_on_the_symmetric_scene_swings_beside_it():
    """The undiscounted-progress policy (seed 0, 120K checkpoint; README) from the top: 3.0 cm
    sideways on the hard scene, short of the target, but 4.7 and 10.6 cm with the distraction 1 and
    2 cm to its right, passing it on the left each time, as the expert does (13.4 and 12.1 cm)."""
    from planners.base import make_planner
    from planners.sac_runs import DATA

    policy = DATA / "sac-legible-arc-w300-demos-undiscounted25" / "seed0" / "policy_120k.zip"
    planners = {"expert": make_planner("expert"),
                "policy": make_planner("sac-arc-w300-demos", policy_path=policy)}
    rows = {(r["planner"], r["distraction_offset"]): r for r in hard_scene_rows(
        planners, make_planner("straight"), ("top",), offsets=(0.0, -0.01, -0.02))}
    assert rows["policy", 0.0]["sideways_swing"] == pytest.approx(0.030, abs=0.002)
    assert not rows["policy", 0.0]["meets_target"] and rows["expert", 0.0]["meets_target"]
    for offset, swing, expert_swing in ((-0.01, 0.047, 0.134), (-0.02, 0.106, 0.121)):
        assert rows["policy", offset]["sideways_signed"] == pytest.approx(swing, abs=0.002)
        assert rows["expert", offset]["sideways_signed"] == pytest.approx(expert_swing, abs=0.002)


@pytest.mark.slow
def test_the_expert_rises_over_the_distraction_from_the_side_and_the_straight_reach_does_not():
    from planners.base import make_planner

    straight = make_planner("straight")
    rows = {(r["planner"], r["viewpoint"]): r
            for r in hard_scene_rows({"straight": straight, "expert": make_planner("expert")}, straight)}
    assert rows["straight", "side"]["rise_over_straight"] == pytest.approx(0.0)
    assert not rows["straight", "side"]["meets_target"] and not rows["straight", "top"]["meets_target"]
    assert rows["expert", "side"]["meets_target"], rows["expert", "side"]


@pytest.mark.slow
def test_the_shipped_legibility_reward_policy_leaves_the_straight_path_as_its_observer_needs():
    """The README's hard-scene figures: sac-legible (200K) rises over the distraction from the
    side; Eq. 1's sac does not (the issue's finding). (From the top sac-legible swings only 2.8 cm,
    short of the 5 cm target: the README says so.)"""
    from planners.base import make_planner

    straight = make_planner("straight")
    rows = {(r["planner"], r["viewpoint"]): r for r in hard_scene_rows(
        {"sac": make_planner("sac"), "sac-legible": make_planner("sac-legible")}, straight)}
    assert rows["sac-legible", "side"]["meets_target"], rows["sac-legible", "side"]
    assert rows["sac-legible", "side"]["rise_over_straight"] > rows["sac", "side"]["rise_over_straight"] + 0.05
    assert rows["sac", "side"]["rise_over_straight"] < 0.05


@pytest.mark.slow
def test_the_shipped_progress_reward_policy_rises_from_the_side_and_swings_from_the_top():
    """The README's hard-scene figures for sac-progress (seed 0, 200K): the legibility term paid
    per unit of progress lifts the tool tip over the distraction from the side (+0.100 m over the
    straight reach) and swings it around from the top (0.073 m sideways): both targets, where
    sac-legible meets only the side one on seed 0."""
    from planners.base import make_planner

    rows = {(r["planner"], r["viewpoint"]): r for r in hard_scene_rows(
        {"sac-progress": make_planner("sac-progress")}, make_planner("straight"))}
    assert rows["sac-progress", "side"]["meets_target"] and rows["sac-progress", "top"]["meets_target"], rows
    assert rows["sac-progress", "side"]["rise_over_straight"] == pytest.approx(0.100, abs=0.002)
    assert rows["sac-progress", "top"]["sideways_swing"] == pytest.approx(0.073, abs=0.002)


@pytest.mark.slow
@pytest.mark.parametrize("rule, rise, swing", [("score", 0.114, 0.061), ("arc", 0.112, 0.095),
                                               ("arc-w300-demos", 0.115, 0.085), ("undiscounted", 0.120, 0.076),
                                               ("v2-final", 0.127, 0.060)])
def test_the_shipped_progress_rule_policies_rise_from_the_side_and_swing_from_the_top(rule, rise, swing):
    """The README's hard-scene figures for sac-score and sac-arc (seed 0, 200K; the progress term
    under the score and the arc rule, weight 150): +0.114 m and +0.112 m over the straight reach
    from the side, 0.061 m and 0.095 m sideways from the top, both targets; their RL-Mix, told the
    side from the top, does not swing (0.013 m and 0.016 m). sac-arc-w300-demos (seed 0, 200K;
    arc at weight 300 with the demonstrations): +0.115 m and 0.085 m, its RL-Mix 0.016 m.
    sac-undiscounted (the same with the progress term undiscounted over 25 steps; seed 0, 200K):
    +0.120 m and 0.076 m, its RL-Mix 0.017 m. sac-v2-final (LegibleReach-v2, the precision bonus
    over the last second; seed 0, 150K): +0.127 m and 0.060 m, its RL-Mix 0.033 m."""
    from planners.base import make_planner

    policy, ablation = f"sac-{rule}", f"rlmix-{rule}"
    rows = {(r["planner"], r["viewpoint"]): r for r in hard_scene_rows(
        {policy: make_planner(policy), ablation: make_planner(ablation)}, make_planner("straight"))}
    assert rows[policy, "side"]["meets_target"] and rows[policy, "top"]["meets_target"], rows
    assert rows[policy, "side"]["rise_over_straight"] == pytest.approx(rise, abs=0.002)
    assert rows[policy, "top"]["sideways_swing"] == pytest.approx(swing, abs=0.002)
    assert not rows[ablation, "top"]["meets_target"]


@pytest.mark.slow
def test_the_shipped_focus_demos_policy_rises_from_the_side_but_seed_0_does_not_swing_from_the_top():
    """The README's hard-scene figures for sac-focus-demos (seed 0, 200K, the planner's policy):
    +0.113 m over the straight reach from the side (met), 0.027 m sideways from the top, short of
    the 5 cm target (seeds 1 and 2 swing 0.074 and 0.061 m: the README gives all three)."""
    from planners.base import make_planner

    rows = {(r["planner"], r["viewpoint"]): r for r in hard_scene_rows(
        {"sac-focus-demos": make_planner("sac-focus-demos")}, make_planner("straight"))}
    assert rows["sac-focus-demos", "side"]["meets_target"], rows
    assert rows["sac-focus-demos", "side"]["rise_over_straight"] == pytest.approx(0.113, abs=0.002)
    assert not rows["sac-focus-demos", "top"]["meets_target"]
    assert rows["sac-focus-demos", "top"]["sideways_swing"] == pytest.approx(0.027, abs=0.002)


@pytest.mark.slow
@pytest.mark.parametrize("seed, rise, swing", [(1, 0.126, 0.074), (2, 0.128, 0.061)])
def test_every_shipped_seed_of_the_v2_final_policy_rises_from_the_side_and_swings_from_the_top(seed, rise, swing):
    """The README's per-seed hard-scene figures for sac-v2-final, the sac-legible condition's
    planner (150K; seed 0 is pinned above): seed 1 +0.126 m over the straight reach from the side
    and 0.074 m sideways from the top, seed 2 +0.128 m and 0.061 m; their RL-Mix, told the side
    from the top, does not swing (0.029 m, 0.012 m)."""
    from app.cli_evaluate import _seed_factory  # what `legible evaluate --policy-seed` loads

    on_seed = _seed_factory(seed)
    rows = {(r["planner"], r["viewpoint"]): r for r in hard_scene_rows(
        {"sac-v2-final": on_seed("sac-v2-final"), "rlmix-v2-final": on_seed("rlmix-v2-final")}, on_seed("straight"))}
    assert rows["sac-v2-final", "side"]["policy"].endswith(f"/seed{seed}/policy.zip")
    assert rows["sac-v2-final", "side"]["meets_target"] and rows["sac-v2-final", "top"]["meets_target"], rows
    assert rows["sac-v2-final", "side"]["rise_over_straight"] == pytest.approx(rise, abs=0.002)
    assert rows["sac-v2-final", "top"]["sideways_swing"] == pytest.approx(swing, abs=0.002)
    assert not rows["rlmix-v2-final", "top"]["meets_target"]
