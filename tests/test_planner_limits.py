"""Every shipped planner's trajectory is within the real xArm6's limits, by one wrapper
(planners.base.WithinLimits) and not planner by planner; its metadata says what was retimed."""

import numpy as np
import pytest

from planners.base import Planner, WithinLimits, make_planner
from planners.registry import PLANNER_NAMES
from robot.limits import motion_peaks
from robot.scenario import Scenario
from robot.timing import interpolated_peaks
from robot.viewpoint import Viewpoint


@pytest.fixture(scope="module")
def planners():
    return {name: make_planner(name) for name in PLANNER_NAMES}


@pytest.mark.parametrize("view", ["side", "top"])
def test_every_shipped_planner_is_within_limits(planners, view):
    scenario = Scenario.sample(10_005, viewpoint=Viewpoint.parse(view))
    for name, planner in planners.items():
        assert isinstance(planner, WithinLimits) and isinstance(planner, Planner) and planner.name == name
        trajectory = planner.plan(scenario)
        peaks = motion_peaks(trajectory.times, trajectory.joints, trajectory.tip_positions)
        assert peaks.within_limits, (name, view, peaks)
        assert interpolated_peaks(trajectory, 250.0).within_limits, (name, view)  # between the samples too
        assert "retimed" in trajectory.metadata, name
        if trajectory.metadata["retimed"]:
            info = trajectory.metadata["retimed"]
            assert info["by"] == "toppra" and info["duration_after"] >= info["duration_before"]


def test_sac_on_v1_moves_within_the_speed_limits_by_itself():
    """The paper's `sac` is trained on LegibleReach-v1: its own motion (before any retiming)
    stays within 180 deg/s at every joint and 1 m/s at the tool tip."""
    from robot.limits import XARM6_LIMITS

    for seed, view in ((10_005, "side"), (10_006, "top")):
        raw = make_planner("sac", limits=None).plan(Scenario.sample(seed, viewpoint=Viewpoint.parse(view)))
        peaks = motion_peaks(raw.times, raw.joints, raw.tip_positions)
        assert raw.success, (seed, view)
        assert peaks.joint_speed <= min(XARM6_LIMITS.joint_speed) + 1e-6, (seed, view, peaks)
        assert peaks.tool_speed <= XARM6_LIMITS.tool_speed + 1e-6, (seed, view, peaks)


def test_a_policy_faster_than_the_arm_is_retimed_and_keeps_its_metadata():
    from planners.sac import DATA

    v0_policy = DATA / "sac" / "seed0" / "policy.zip"  # trained on v0 (motor model only): it dashes
    scenario = Scenario.sample(10_005, viewpoint=Viewpoint.parse("side"))
    raw = make_planner("sac", limits=None, policy_path=v0_policy).plan(scenario)
    assert not motion_peaks(raw.times, raw.joints, raw.tip_positions).within_limits
    retimed = make_planner("sac", policy_path=v0_policy).plan(scenario)
    info = retimed.metadata["retimed"]
    assert info["peak_tool_speed_before"] == pytest.approx(
        motion_peaks(raw.times, raw.joints, raw.tip_positions).tool_speed)
    assert motion_peaks(retimed.times, retimed.joints, retimed.tip_positions).within_limits
    assert retimed.metadata["told_viewpoint"] == "side"  # the planner's own metadata is kept


def test_wrapper_keeps_the_planner_interface(planners):
    rlmix = planners["rlmix"]
    assert rlmix.supports(Viewpoint.parse("side")) and not rlmix.supports(Viewpoint.parse("-45,30"))
    assert len(planners["expert"].library) == 60  # attributes of the wrapped planner


def test_on_step_streams_the_trajectory_returned(planners):
    seen = []
    trajectory = planners["sac"].plan(Scenario.on_the_way("top"), on_step=seen.append)
    assert len(seen) == len(trajectory) - 1  # every state after the start, as robot.rollout streams them
    np.testing.assert_allclose([s["time"] for s in seen], trajectory.times[1:] - trajectory.times[0])
    np.testing.assert_allclose(np.array([s["joints"] for s in seen]), trajectory.joints[1:])
    np.testing.assert_allclose(np.array([s["tip"] for s in seen]), trajectory.tip_positions[1:])
