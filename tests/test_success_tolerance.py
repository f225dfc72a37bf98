"""The 2 cm success tolerance has one source, ``robot.trajectory.SUCCESS_TOLERANCE``: the env's
``is_success``, a planned trajectory's ``success``, its first arrival and the equal-timed motion
all switch at that distance from the goal (the real model, a real straight reach)."""

import numpy as np
import pytest

from robot.env import EnvConfig, LegibleReachEnv
from robot.kinematics import straight_reach, trajectory_from_joints
from robot.scenario import Scenario
from robot.timing import equal_timing
from robot.trajectory import PAPER_SUCCESS_TOLERANCE, SUCCESS_TOLERANCE, first_arrival


def test_the_env_config_defaults_are_the_constants():
    config = EnvConfig()
    assert (config.success_tolerance, config.paper_success_tolerance) == (SUCCESS_TOLERANCE, PAPER_SUCCESS_TOLERANCE)
    assert EnvConfig.v0().success_tolerance == SUCCESS_TOLERANCE


@pytest.mark.parametrize("margin, reached", [(-2e-3, True), (2e-3, False)])
def test_every_success_judgement_switches_at_the_one_tolerance(margin, reached):
    reach = straight_reach(Scenario.on_the_way("side"), duration=3.0)
    end = reach.tip_positions[-1]
    # The same joint motion, judged against a goal moved to just inside / outside 2 cm of its end.
    goal = tuple(float(v) for v in end + np.array([SUCCESS_TOLERANCE + margin, 0.0, 0.0]))
    scene = Scenario(goal, reach.scenario.distraction, reach.scenario.viewpoint)
    motion = trajectory_from_joints(reach.times, reach.joints, scene, "straight")
    assert motion.success is reached
    assert (first_arrival(motion) is not None) is reached
    assert equal_timing(motion, 2.4, 3.0).success is reached
    env = LegibleReachEnv(EnvConfig(control_mode="position"))
    env.reset(options={"scenario": scene, "qpos": reach.joints[-1]})
    *_, info = env.step(reach.joints[-1])
    assert abs(info["d_goal"] - (SUCCESS_TOLERANCE + margin)) < 1e-3
    assert info["is_success"] is reached and info["is_success_10cm"]
