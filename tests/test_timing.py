"""robot.timing on the real MuJoCo model: toppra retiming to the xArm6's limits keeps the path and
fixes the speed; equal timing arrives when asked and lasts as long as asked."""

import numpy as np
import pytest

from planners.base import make_planner
from robot.kinematics import straight_reach
from robot.legibility import legibility_score
from robot.limits import XARM6_LIMITS, ArmLimits, motion_peaks
from robot.scenario import Scenario
from robot.timing import (
    TimingError,
    equal_timing,
    interpolated_peaks,
    retime_to_limits,
    sample_period,
    scaled_equal_timing,
)
from robot.trajectory import first_arrival
from robot.viewpoint import Viewpoint


def peaks(trajectory, limits=XARM6_LIMITS):
    return motion_peaks(trajectory.times, trajectory.joints, trajectory.tip_positions, limits)


def distance_to_polyline(points, polyline):
    """Each point's distance to the nearest segment of ``polyline``."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    length2 = np.maximum(np.sum(ab**2, axis=1), 1e-18)
    t = np.clip(np.einsum("pij,ij->pi", points[:, None, :] - a[None], ab) / length2, 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - nearest, axis=2), axis=1)


@pytest.fixture(scope="module")
def fast_straight():
    """A straight reach in 0.6 s: about 4.3 rad/s at a joint and 1.3 m/s at the tool tip."""
    return straight_reach(Scenario.on_the_way("side"), duration=0.6)


@pytest.fixture(scope="module")
def sac_trajectory():
    """The v0 SAC policy (data/sac/seed0, the motor model only) on a held-out scene: faster than the real arm."""
    from planners.sac import DATA

    return make_planner("sac", limits=None, policy_path=DATA / "sac" / "seed0" / "policy.zip").plan(
        Scenario.sample(10_000, viewpoint=Viewpoint.parse("top")))


def test_fast_straight_reach_comes_back_within_limits(fast_straight):
    before = peaks(fast_straight)
    assert not before.within_limits and before.joint_speed > 4.0 and before.tool_speed > 1.2
    retimed = retime_to_limits(fast_straight)
    after = peaks(retimed)
    assert after.within_limits
    assert interpolated_peaks(retimed, 250.0).within_limits  # between the samples too, as an arm plays it
    assert after.joint_speed <= np.pi and after.tool_speed <= 1.0
    assert after.joint_acceleration <= XARM6_LIMITS.joint_acceleration[0] * 1.05  # finite differences at 25 Hz
    # same path: every retimed tool-tip sample lies on the original's straight line
    assert distance_to_polyline(retimed.tip_positions, fast_straight.tip_positions).max() < 0.003
    np.testing.assert_allclose(retimed.joints[0], fast_straight.joints[0], atol=1e-9)
    np.testing.assert_allclose(retimed.joints[-1], fast_straight.joints[-1], atol=1e-6)
    assert sample_period(retimed) == pytest.approx(0.04)
    assert retimed.success
    info = retimed.metadata["retimed"]
    assert info["by"] == "toppra"
    assert info["duration_before"] == pytest.approx(0.6)
    assert info["duration_after"] == pytest.approx(retimed.duration) and retimed.duration > 0.6
    assert info["peak_joint_speed_before"] == pytest.approx(before.joint_speed)
    assert info["peak_tool_speed_before"] == pytest.approx(before.tool_speed)


def test_tool_speed_is_its_own_constraint(fast_straight):
    """With joint limits out of the way, only the tool-tip bound (on toppra's path velocity)
    can bring the tip down to 0.5 m/s."""
    tool_only = ArmLimits(joint_speed=(100.0,) * 6, joint_acceleration=(1000.0,) * 6, tool_speed=0.5)
    retimed = retime_to_limits(fast_straight, tool_only)
    after = peaks(retimed, tool_only)
    # the bound is what shaped it: the tip runs close to 0.5 m/s, never above
    assert after.within_limits and 0.45 < after.tool_speed <= 0.5


def test_never_faster_than_the_original(fast_straight):
    """Retiming slows what is too fast and keeps the rest: a slow hold after the fast reach stays."""
    hold = 25  # one second at the goal
    times = np.concatenate([fast_straight.times, fast_straight.times[-1] + 0.04 * np.arange(1, hold + 1)])
    extended = type(fast_straight)(
        times, np.vstack([fast_straight.joints, np.repeat(fast_straight.joints[-1:], hold, 0)]),
        np.vstack([fast_straight.tip_positions, np.repeat(fast_straight.tip_positions[-1:], hold, 0)]),
        np.vstack([fast_straight.tip_orientations, np.repeat(fast_straight.tip_orientations[-1:], hold, 0)]),
        fast_straight.scenario, "straight", True)
    retimed = retime_to_limits(extended)
    assert peaks(retimed).within_limits
    arrival_before, arrival_after = first_arrival(extended), first_arrival(retimed)
    assert retimed.times[arrival_after] > extended.times[arrival_before]
    # the hold keeps its length within one sample
    hold_before = extended.duration - extended.times[arrival_before]
    hold_after = retimed.duration - retimed.times[arrival_after]
    assert abs(hold_after - hold_before) <= 0.04 + 1e-9


def test_sac_trajectory_retimed_on_its_path(sac_trajectory):
    assert not peaks(sac_trajectory).within_limits
    retimed = retime_to_limits(sac_trajectory)
    assert peaks(retimed).within_limits
    assert retimed.success == sac_trajectory.success
    assert distance_to_polyline(retimed.tip_positions, sac_trajectory.tip_positions).max() < 0.005
    assert retimed.duration >= sac_trajectory.duration


@pytest.fixture(scope="module")
def curving_motion():
    """A curving path whose samples are within the limits and whose interpolation is not: the
    sac-arc-w300-demos seed-0 policy on held-out scene 10022, side (0.97 m/s at the samples,
    1.055 m/s between them, as the arm's PCHIP plays it)."""
    from planners.sac import DATA

    policy = DATA / "sac-legible-arc-w300-demos" / "seed0" / "policy.zip"
    return make_planner("sac-arc-w300-demos", limits=None, policy_path=policy).plan(
        Scenario.sample(10_022, viewpoint=Viewpoint.parse("side")))


def test_overshoot_between_samples_tightens_the_margin_by_what_was_measured(curving_motion):
    """toppra's samples hold to the margin while the interpolation between them runs ~9% faster,
    so a fixed 0.97 step needed five tries (four failed, and `legible evaluate` stopped on it).
    Tightening by the measured overshoot retimes it at the second try."""
    assert peaks(curving_motion).within_limits and not interpolated_peaks(curving_motion, 250.0).within_limits
    retimed = retime_to_limits(curving_motion)
    assert peaks(retimed).within_limits and interpolated_peaks(retimed, 250.0).within_limits
    assert 0.85 < retimed.metadata["retimed"]["margin"] < 0.97 * 0.97  # one step, past the old second try
    assert distance_to_polyline(retimed.tip_positions, curving_motion.tip_positions).max() < 0.005


def test_retiming_that_cannot_fit_says_what_it_tried(curving_motion):
    """Out of attempts, the error names the speeds between the samples at each margin tried."""
    from robot.timing import RetimingConfig

    with pytest.raises(TimingError, match=r"as the arm plays it .*margin 0\.970: [0-9.]+ rad/s, 1\.0[0-9]+ m/s"):
        retime_to_limits(curving_motion, config=RetimingConfig(attempts=1))


def test_within_limits_comes_back_unchanged():
    slow = straight_reach(Scenario.on_the_way("top"), duration=4.0)
    assert peaks(slow).within_limits
    same = retime_to_limits(slow)
    np.testing.assert_array_equal(same.times, slow.times)
    np.testing.assert_array_equal(same.joints, slow.joints)
    assert same.metadata["retimed"] is False


@pytest.mark.parametrize("name", ["fast_straight", "sac_trajectory"])
def test_equal_timing_arrives_on_time_and_lasts(request, name):
    source = request.getfixturevalue(name)
    timed = equal_timing(source, arrival_time=2.4, duration=4.0)
    assert timed.duration == pytest.approx(4.0)
    assert sample_period(timed) == pytest.approx(sample_period(source))
    arrival = first_arrival(timed)
    assert arrival is not None and abs(timed.times[arrival] - 2.4) <= 0.04 + 1e-9
    assert peaks(timed).within_limits and interpolated_peaks(timed, 250.0).within_limits
    # its own path, up to the original's first arrival, then held
    source_end = first_arrival(source)
    assert distance_to_polyline(timed.tip_positions, source.tip_positions[:source_end + 1]).max() < 0.005
    np.testing.assert_allclose(timed.joints[timed.times >= 2.4], timed.joints[-1][None].repeat(
        int(np.sum(timed.times >= 2.4)), 0), atol=1e-9)
    assert timed.metadata["timing"]["arrival_time"] == 2.4 and timed.metadata["timing"]["law"] == "minimum-jerk"


def test_equal_timing_gives_every_planner_the_same_clock(fast_straight, sac_trajectory):
    a = equal_timing(fast_straight, 2.4, 4.0)
    b = equal_timing(sac_trajectory, 2.4, 4.0)
    np.testing.assert_allclose(a.times, b.times)
    assert abs(a.times[first_arrival(a)] - b.times[first_arrival(b)]) <= 0.04 + 1e-9


def test_equal_timing_refuses_what_the_arm_cannot_do(fast_straight):
    with pytest.raises(TimingError, match="too fast"):
        equal_timing(fast_straight, arrival_time=0.3, duration=4.0)
    with pytest.raises(TimingError, match="arrival_time"):
        equal_timing(fast_straight, arrival_time=3.0, duration=2.0)


def test_grazing_a_joint_range_is_clamped_and_leaving_it_is_refused():
    """MuJoCo's soft joint limits let a position servo overshoot a range end by ~1e-5 rad; that is
    clamped (the SDK accepts 0.1 deg). Leaving a range by a degree cannot be fixed by timing."""
    from dataclasses import replace

    slow = straight_reach(Scenario.on_the_way("top"), duration=4.0)
    top = float(slow.joints[:, 2].max())
    ranges = list(XARM6_LIMITS.joint_ranges)
    ranges[2] = (ranges[2][0], top - 5e-5)
    grazed = replace(XARM6_LIMITS, joint_ranges=tuple(ranges))
    assert not peaks(slow, grazed).within_limits
    clamped = retime_to_limits(slow, grazed)
    assert peaks(clamped, grazed).within_limits and clamped.metadata["retimed"] is False
    assert clamped.metadata["clamped_to_joint_range"] == pytest.approx(5e-5)
    assert np.abs(clamped.joints - slow.joints).max() <= 5e-5 + 1e-12
    ranges[2] = (ranges[2][0], top - np.radians(1.0))
    with pytest.raises(TimingError, match="joint range"):
        retime_to_limits(slow, replace(XARM6_LIMITS, joint_ranges=tuple(ranges)))


def test_a_path_too_long_for_the_common_arrival_time_is_played_under_the_law_slowed(fast_straight, sac_trajectory):
    with pytest.raises(TimingError, match="too fast") as refused:
        equal_timing(fast_straight, arrival_time=0.3, duration=0.5)
    assert refused.value.needed_time > 0.3
    timed, scale = scaled_equal_timing(fast_straight, arrival_time=0.3, duration=0.5)
    assert scale >= refused.value.needed_time / 0.3
    assert timed.duration == pytest.approx(0.5 * scale, abs=0.04)
    assert peaks(timed).within_limits and interpolated_peaks(timed, 250.0).within_limits
    arrival = first_arrival(timed)
    assert abs(timed.times[arrival] - 0.3 * scale) <= 0.04 + 1e-9
    # slowing the whole law leaves the time-weighted score where it was, up to sampling (coarse
    # over this 0.7 s motion's 18 samples; to 1e-4 over a 2.4 s one): the path's own figure
    view = Viewpoint.parse("side")
    for source, arrival_time, duration, tolerance in ((timed, 0.3 * scale, 0.5 * scale, 0.005),
                                                      (sac_trajectory, 2.4, 4.0, 1e-4)):
        played = equal_timing(source, arrival_time, duration)
        slower = equal_timing(source, arrival_time * 1.3, duration * 1.3)
        assert legibility_score(played, view, until=first_arrival(played)) == pytest.approx(
            legibility_score(slower, view, until=first_arrival(slower)), abs=tolerance)
        assert legibility_score(played, view) == pytest.approx(legibility_score(slower, view), abs=tolerance)
    # where the common law is feasible it is the one used
    common, one = scaled_equal_timing(sac_trajectory, 2.4, 4.0)
    assert one == 1.0
    np.testing.assert_array_equal(common.joints, equal_timing(sac_trajectory, 2.4, 4.0).joints)
