"""The ``"arc-approach"`` progress rule: the arc rule's path s counts only the steps that bring
the tool tip closer to the goal than it has been, so that jitter beside the goal, or a loop that
comes back, is not paid as progress again (the arc rule pays it: docs/planners.md measured up to
6 of return after step 20 for `sac-undiscounted` hovering 2-4 cm off the goal)."""

import numpy as np
import pytest

from robot.env import LegibleReachEnv
from robot.kinematics import InverseKinematics
from robot.legibility import progress_legibility
from robot.reward import RewardConfig, approach_travel, remaining_progress
from robot.rollout import rollout
from robot.scenario import Scenario


def test_approach_travel_counts_only_the_steps_that_end_closer_than_ever():
    distances = [0.5, 0.4, 0.45, 0.4, 0.35]  # a step back, a return to 0.4 (no closer), then closer
    steps = [0.1, 0.05, 0.05, 0.05]
    assert approach_travel(distances, steps) == pytest.approx([0.0, 0.1, 0.1, 0.1, 0.15])
    assert remaining_progress("arc-approach", 0.3, 0.3, travelled=0.1) == pytest.approx(0.75)


def _reach_then_jitter(rule: str):
    """Reach to 1.5 cm above the goal in 40 steps, then move 3 cm back and forth beside it: the
    env's progress payments per step and the rolled-out trajectory."""
    reward = RewardConfig(legibility_progress_weight=10.0, legibility_progress_rule=rule)
    env = LegibleReachEnv(control_mode="position", reward=reward)
    scenario = Scenario.on_the_way("side")
    env.reset(options={"scenario": scenario})
    start_q, (_, quat) = env.data.qpos[:6].copy(), env.tool_tip()
    ik = InverseKinematics()
    near, _ = ik.solve(np.asarray(scenario.goal) + [0, 0, 0.015], quat, start_q)
    beside, _ = ik.solve(np.asarray(scenario.goal) + [0.03, 0, 0.015], quat, near)
    path = [start_q + (near - start_q) * min(1.0, k / 40) for k in range(50)]
    path += [beside if (k // 5) % 2 == 0 else near for k in range(50)]
    seen: list = []
    trajectory = rollout(env, lambda _obs, step: path[min(step, len(path) - 1)], scenario, "test", on_step=seen.append)
    return seen, trajectory, scenario


def test_jitter_beside_the_goal_is_paid_under_arc_and_not_under_arc_approach():
    arc, _, _ = _reach_then_jitter("arc")
    approach, trajectory, scenario = _reach_then_jitter("arc-approach")
    assert [i["d_goal"] for i in arc] == pytest.approx([i["d_goal"] for i in approach])  # the same motion
    closest = np.minimum.accumulate([i["d_goal"] for i in approach])
    jitter = range(60, len(approach))  # settled at the near point, then back and forth
    assert min(approach[k]["d_goal"] for k in jitter) >= closest[59] - 1e-4  # no new closest point there

    assert sum(arc[k]["reward_legibility_progress"] for k in jitter) > 0.01  # each return is paid again
    assert sum(approach[k]["progress"] for k in jitter) == pytest.approx(0.0, abs=1e-6)
    # On the way in, which approaches all along, both rules pay alike.
    on_the_way = sum(i["reward_legibility_progress"] for i in approach[:40])
    assert on_the_way == pytest.approx(sum(i["reward_legibility_progress"] for i in arc[:40]), rel=0.05)
    assert on_the_way > 1.0
    # The env pays over the episode what progress_legibility integrates over the path.
    paid = sum(i["reward_legibility_progress"] for i in approach) / 10.0
    assert paid == pytest.approx(progress_legibility(trajectory, scenario.viewpoint, rule="arc-approach"), abs=1e-6)
