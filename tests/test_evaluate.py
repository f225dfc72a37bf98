"""planners.evaluate's speed columns and equal-timing legibility: the same path played at two
speeds differs in native legibility and not under equal timing, so the split into path and
speed means what it says."""

import math

import numpy as np
import pytest

from planners import evaluate as ev
from robot.env import EnvConfig
from robot.kinematics import straight_reach
from robot.limits import motion_peaks
from robot.scenario import Scenario
from robot.timing import retime_to_limits
from robot.trajectory import Trajectory


@pytest.fixture(scope="module")
def scenario():
    return Scenario.on_the_way("side")


def held(trajectory, until=4.0):
    """``trajectory`` followed by a rest at its last pose to ``until`` seconds (a 4 s episode)."""
    extra = np.arange(1, int(round((until - trajectory.duration) / 0.04)) + 1)
    last = {name: np.repeat(getattr(trajectory, name)[-1:], len(extra), 0)
            for name in ("joints", "tip_positions", "tip_orientations")}
    return Trajectory(np.concatenate([trajectory.times, trajectory.times[-1] + 0.04 * extra]),
                      *(np.vstack([getattr(trajectory, name), last[name]]) for name in last),
                      trajectory.scenario, trajectory.planner, trajectory.success, trajectory.metadata)


@pytest.fixture(scope="module")
def slow_and_fast(scenario):
    """One straight path at two speeds, each a 4 s episode: a 4 s reach (within the limits), and
    a 0.6 s reach retimed to the limits (0.72 s) then resting at the goal."""
    return straight_reach(scenario, duration=4.0), held(retime_to_limits(straight_reach(scenario, duration=0.6)))


def test_tolerances_come_from_the_env_config():
    config = ev.EvaluationConfig()
    assert config.success_tolerance == EnvConfig().success_tolerance
    assert config.paper_tolerance == EnvConfig().paper_success_tolerance


def test_equal_timing_removes_the_speed_difference(scenario, slow_and_fast):
    slow, fast = (ev.episode_metrics(t, scenario.viewpoint) for t in slow_and_fast)
    # natively the fast reach is over early and its wait at the goal counts as certainty
    assert fast["legibility"] > slow["legibility"] + 0.1
    # played on the common time law, the two are the same path: the same figures
    assert fast["legibility_equal"] == pytest.approx(slow["legibility_equal"], abs=0.01)
    assert fast["legibility_to_goal_equal"] == pytest.approx(slow["legibility_to_goal_equal"], abs=0.01)
    assert 0.5 < slow["legibility_equal"] < 1.0


def test_speed_columns(scenario, slow_and_fast):
    slow_traj, fast_traj = slow_and_fast
    slow, fast = (ev.episode_metrics(t, scenario.viewpoint) for t in slow_and_fast)
    peaks = motion_peaks(slow_traj.times, slow_traj.joints, slow_traj.tip_positions)
    assert slow["peak_joint_speed"] == pytest.approx(peaks.joint_speed)
    assert slow["peak_tool_speed"] == pytest.approx(peaks.tool_speed)
    assert slow["within_limits"] and not slow["retimed"]
    assert slow["native_peak_tool_speed"] == slow["peak_tool_speed"]
    assert fast["within_limits"] and fast["retimed"]
    assert fast["native_peak_joint_speed"] > 4.0 > math.pi >= fast["peak_joint_speed"]  # the 0.6 s reach's own speed
    raw = ev.episode_metrics(straight_reach(scenario, duration=0.6), scenario.viewpoint)
    assert not raw["within_limits"] and raw["peak_tool_speed"] > 1.0


def test_equal_timing_too_short_for_the_path_slows_the_law_and_keeps_the_path_s_score(scenario, slow_and_fast):
    # 0.2 s is too short for this path within the limits: before session 22 its equal-timing
    # figures were left empty, so the comparison dropped exactly the paths that take longest
    rushed = ev.EvaluationConfig(equal_arrival_time=0.2, equal_duration=4.0)
    metrics = ev.episode_metrics(slow_and_fast[0], scenario.viewpoint, rushed)
    common = ev.episode_metrics(slow_and_fast[0], scenario.viewpoint)
    assert metrics["equal_time_scale"] > 2.0 and common["equal_time_scale"] == 1.0
    # the law slowed as a whole: the to-goal score is the path's, whatever the arrival time asked
    # (up to sampling, coarse over a 0.7 s motion: tests/test_timing.py checks 1e-4 over 2.4 s)
    assert metrics["legibility_to_goal_equal"] == pytest.approx(common["legibility_to_goal_equal"], abs=0.01)
    assert 0.5 < metrics["legibility_equal"] < 1.0 and not math.isnan(metrics["legibility"])
    row = {"planner": "straight", "viewpoint": "side", "seed": 0, **metrics}
    (summary,) = ev.summarise([row, {**row, "seed": 1, **common}])
    assert summary["equal_slowed_episodes"] == 1


def test_summary_takes_speed_peaks_as_maxima_and_rates(scenario, slow_and_fast):
    rows = [{"planner": "straight", "viewpoint": "side", "seed": i, **ev.episode_metrics(t, scenario.viewpoint)}
            for i, t in enumerate(slow_and_fast)]
    (summary,) = ev.summarise(rows)
    assert summary["peak_joint_speed"] == max(r["peak_joint_speed"] for r in rows)
    assert summary["native_peak_joint_speed"] == max(r["native_peak_joint_speed"] for r in rows)
    assert summary["within_limits_rate"] == 1.0 and summary["retimed_rate"] == 0.5
    assert summary["legibility_equal"] == pytest.approx(np.mean([r["legibility_equal"] for r in rows]))


def test_bad_equal_timing_config_is_refused():
    with pytest.raises(ValueError, match="equal_arrival_time"):
        ev.EvaluationConfig(equal_arrival_time=5.0, equal_duration=4.0)


class LeavesAJointRange:
    """The straight reach with its elbow (J3, range -225..11 deg) bent to 20 deg on odd seeds:
    no timing can make that motion, and ``WithinLimits`` says so with a TimingError."""

    name = "leaves-range"

    def plan(self, scenario):
        reach = straight_reach(scenario, duration=3.0)
        if scenario.seed % 2:
            reach.joints[len(reach) // 2:, 2] = np.radians(20.0)
        return reach


def test_an_episode_without_a_motion_is_a_recorded_failure_not_a_lost_run(tmp_path):
    from planners.base import WithinLimits, make_planner

    config = ev.EvaluationConfig(episodes=2, viewpoints=("side",))
    result = ev.evaluate(config, {"straight": make_planner("straight"), "leaves-range": WithinLimits(LeavesAJointRange())},
                         progress=False)
    rows = {(r["planner"], r["seed"]): r for r in result.rows}
    assert len(rows) == 4  # both planners, both scenes: nothing lost
    failed = rows[("leaves-range", 10_001)]
    assert failed["error"].startswith("TimingError: ") and "joint range" in failed["error"]
    assert failed["success"] is False and math.isnan(failed["legibility"]) and math.isnan(failed["path_length"])
    assert rows[("leaves-range", 10_000)]["error"] == "" and rows[("leaves-range", 10_000)]["success"]
    summary = {s["planner"]: s for s in result.summary}
    assert summary["leaves-range"]["failed_episodes"] == 1 and summary["leaves-range"]["success_rate"] == 0.5
    # the means are those of the episode that has a motion
    assert summary["leaves-range"]["legibility"] == pytest.approx(rows[("leaves-range", 10_000)]["legibility"])
    assert summary["leaves-range"]["within_limits_rate"] == 1.0
    assert summary["straight"]["failed_episodes"] == 0
    text = ev.write_csv(result.rows, tmp_path / "rows.csv", ev.ROW_FIELDS).read_text()
    assert "TimingError" in text and text.splitlines()[0].endswith(",error")
