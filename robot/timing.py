"""Time laws for planned motions: retiming to the real xArm6's limits, and equal timing.

``retime_to_limits`` keeps a trajectory's path and changes only its timing, so that joint speed,
joint acceleration and tool-tip speed stay within ``robot.limits`` (toppra, the TOPP-RA
time-optimal path parameterisation of Pham & Pham 2018). The path is the joint-space cubic
spline through the samples, parameterised by the trajectory's own time ``s = t``; besides the
arm's limits the path speed is capped at ``ds/dt <= 1``, so the retimed motion is never faster
than the original anywhere: where the original is within the limits it keeps its own timing
(holds stay holds), and only the parts that are too fast are slowed (with the accelerations
needed to get there). The tool-tip speed is a constraint on the path velocity: with
``p'(s) = J(q(s)) q'(s)`` (the tool tip's MuJoCo Jacobian) the tip moves at ``|p'(s)| ds/dt``, so
``(ds/dt)^2 <= (v_max / |p'(s)|)^2`` at every grid point, a bound on toppra's state ``x = (ds/dt)^2``.

``equal_timing`` re-parameterises a trajectory's path (up to its first arrival at the goal) with
one common time law: minimum-jerk progress along the path's arc length, arriving at a given
time, then held. The arc length is the tool tip's (what the observer sees and what legibility
measures) plus ``EqualTimingConfig.joint_arc_weight`` (0.1 m) per radian of joint motion, so that
joints turning while the tip moves little are not rushed past the arm's joint speed limit.
``scaled_equal_timing`` slows that law as a whole (arrival and hold) for a path too long to be
played within the limits by the common arrival time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from robot.kinematics import minimum_jerk, trajectory_from_joints
from robot.limits import XARM6_LIMITS, ArmLimits, MotionPeaks, motion_peaks
from robot.model import forward_kinematics, load_model
from robot.trajectory import SUCCESS_TOLERANCE, Trajectory, first_arrival


class TimingError(ValueError):
    """A time law the arm cannot follow (say, an arrival time too short for the path).
    ``needed_time``: where known, about the shortest arrival time that would be within the limits."""

    def __init__(self, message: str, needed_time: float | None = None) -> None:
        super().__init__(message)
        self.needed_time = needed_time


@dataclass(frozen=True)
class RetimingConfig:
    """How ``retime_to_limits`` discretises and checks."""

    # toppra aims this fraction below each speed limit: it enforces the constraints on its grid
    # points only, and the clip measures speed by finite differences between 25 Hz samples.
    margin: float = 0.97
    grid_per_sample: int = 4  # toppra grid points per original sample interval
    # Each failed check tightens the margin by ``tighten`` times the measured overshoot (limit /
    # peak, at the samples or between them, whichever is worse): the arm's interpolation between
    # 25 Hz samples can run 10% faster than the chords toppra's samples hold to (a policy's
    # curving path; measured on held-out scene 10022), which a fixed step needs five tries for.
    attempts: int = 4
    tighten: float = 0.97
    # The check, before and after, also looks between the samples: the joint angles interpolated
    # (PCHIP, as robot.xarm_export sends them) at this rate, so that the motion is within the
    # limits as the arm plays it and not only at the clip's 25 Hz.
    check_rate: float = 250.0  # Hz
    # Joints past a range end by up to this much (rad) are clamped into it (0.1 deg, the
    # tolerance of the xArm SDK's own range check); further is an error.
    range_tolerance: float = math.radians(0.1)


@dataclass(frozen=True)
class EqualTimingConfig:
    # Arc length = tip_arc_weight x tool-tip metres + joint_arc_weight x joint-space radians.
    # Measured on 200 held-out episodes (5 planners x 2 views x 20), the equal-timing legibility
    # moves by less than 0.01 between 0.02 and 0.3 m/rad or pure joint-space arc length; at
    # 0.02 m/rad five paths (the expert's and BC's, joints turning while the tip moves little)
    # could not arrive in 2.4 s within the joint speed limit, at 0.1 m/rad none.
    joint_arc_weight: float = 0.1  # m per radian
    tip_arc_weight: float = 1.0  # per metre
    # The path ends this far inside the goal's tolerance (m), so the held pose counts as arrived.
    crossing_inset: float = 1e-6


@lru_cache(maxsize=1)
def _model() -> mujoco.MjModel:
    return load_model()


def sample_period(trajectory: Trajectory) -> float:
    """The trajectory's own sample period (the median step; 0.04 s for the 25 Hz rollouts)."""
    return float(np.median(np.diff(trajectory.times)))


def _with_joints(trajectory: Trajectory, times: np.ndarray, joints: np.ndarray, metadata: dict,
                 tolerance: float = SUCCESS_TOLERANCE) -> Trajectory:
    """A trajectory on ``joints`` with its tool-tip pose by forward kinematics on the real model."""
    return trajectory_from_joints(times, joints, trajectory.scenario, trajectory.planner, _model(), tolerance, metadata)


# ---------------------------------------------------------------------------------- toppra
def _tool_speed_constraint(limits: ArmLimits, margin: float):
    """A toppra constraint ``(ds/dt)^2 <= min(1, (v_max / |p'(s)|)^2)``: the tool-tip speed limit,
    and never faster than the original timing (``s`` is the original time)."""
    from toppra.constraint import DiscretizationType, LinearConstraint

    model = _model()
    data = mujoco.MjData(model)
    site = model.site("tool_tip").id
    jacp = np.zeros((3, model.nv))

    class ToolSpeedConstraint(LinearConstraint):
        def __init__(self) -> None:
            super().__init__()
            self.dof = 6
            self.discretization_type = DiscretizationType.Collocation

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            qs = path(gridpoints)
            dqs = path(gridpoints, 1)
            upper = np.ones(len(gridpoints))
            for i, (q, dq) in enumerate(zip(qs, dqs, strict=False)):
                data.qpos[:6] = q
                mujoco.mj_kinematics(model, data)
                mujoco.mj_comPos(model, data)
                mujoco.mj_jacSite(model, data, jacp, None, site)
                tip_rate = float(np.linalg.norm(jacp[:, :6] @ dq))  # |dp/ds|
                if tip_rate > 0:
                    upper[i] = min(1.0, (margin * limits.tool_speed / tip_rate) ** 2)
            xbound = np.column_stack([np.zeros(len(gridpoints)), upper])
            return None, None, None, None, None, None, xbound

    return ToolSpeedConstraint()


def _toppra_joints(trajectory: Trajectory, limits: ArmLimits, margin: float, grid_per_sample: int,
                   period: float) -> tuple[np.ndarray, np.ndarray]:
    import toppra
    from toppra import algorithm, constraint

    path = toppra.SplineInterpolator(trajectory.times, trajectory.joints)
    gridpoints = np.linspace(trajectory.times[0], trajectory.times[-1], grid_per_sample * (len(trajectory) - 1) + 1)
    constraints = [
        constraint.JointVelocityConstraint(margin * limits.joint_speed_array),
        constraint.JointAccelerationConstraint(margin * limits.joint_acceleration_array),
        _tool_speed_constraint(limits, margin),
    ]
    instance = algorithm.TOPPRA(constraints, path, gridpoints=gridpoints, parametrizer="ParametrizeConstAccel")
    timed = instance.compute_trajectory(0.0, 0.0)
    if timed is None:
        raise TimingError(f"toppra could not parameterise the {trajectory.planner} trajectory within the limits "
                          f"({instance.problem_data.return_code})")
    duration = float(timed.duration)
    times = np.arange(int(math.ceil(duration / period - 1e-9)) + 1) * period
    joints = np.asarray(timed(np.minimum(times, duration)))
    return times, joints


def interpolated_peaks(trajectory: Trajectory, rate: float, limits: ArmLimits = XARM6_LIMITS) -> MotionPeaks:
    """Motion peaks of the joint angles interpolated (PCHIP) at ``rate``, tool tip by forward kinematics."""
    from scipy.interpolate import PchipInterpolator

    times = trajectory.times - trajectory.times[0]
    fine = np.arange(int(math.floor(times[-1] * rate + 1e-9)) + 1) / rate
    if fine[-1] < times[-1] - 1e-9:
        fine = np.append(fine, times[-1])
    joints = PchipInterpolator(times, trajectory.joints, axis=0)(fine)
    model = _model()
    data = mujoco.MjData(model)
    tips = np.array([forward_kinematics(model, data, q)[0] for q in joints])
    return motion_peaks(fine, joints, tips, limits)


def speed_ratio(peaks: MotionPeaks, limits: ArmLimits = XARM6_LIMITS) -> float:
    """The peak speeds as a fraction of the limits, the worse of joint and tool tip (> 1: over)."""
    return max(peaks.joint_speed / float(limits.joint_speed_array.min()), peaks.tool_speed / limits.tool_speed)


def within_limits(trajectory: Trajectory, limits: ArmLimits = XARM6_LIMITS,
                  config: RetimingConfig = RetimingConfig()) -> bool:
    """Within ``limits`` at the samples and between them (at ``config.check_rate``)."""
    return (motion_peaks(trajectory.times, trajectory.joints, trajectory.tip_positions, limits).within_limits
            and interpolated_peaks(trajectory, config.check_rate, limits).within_limits)


def retime_to_limits(trajectory: Trajectory, limits: ArmLimits = XARM6_LIMITS,
                     config: RetimingConfig = RetimingConfig()) -> Trajectory:
    """``trajectory`` on the same path, timed so that it respects ``limits`` (toppra), resampled
    at its own sample period; returned unchanged (metadata ``retimed: False``) when within them.
    The peaks in the metadata are those of the samples (what ``robot.limits.motion_peaks`` says)."""
    trajectory, clamped = _clamp_to_ranges(trajectory, limits, config)
    extra = {"clamped_to_joint_range": clamped} if clamped else {}
    before = motion_peaks(trajectory.times, trajectory.joints, trajectory.tip_positions, limits)
    if within_limits(trajectory, limits, config):
        return Trajectory(trajectory.times, trajectory.joints, trajectory.tip_positions, trajectory.tip_orientations,
                          trajectory.scenario, trajectory.planner, trajectory.success,
                          {**trajectory.metadata, "retimed": False, **extra})
    period = sample_period(trajectory)
    margin = config.margin
    ranges = np.asarray(limits.joint_ranges)
    tried = []
    for _ in range(config.attempts):
        times, joints = _toppra_joints(trajectory, limits, margin, config.grid_per_sample, period)
        joints = np.clip(joints, ranges[:, 0], ranges[:, 1])  # the spline may graze a range end between samples
        after_traj = _with_joints(trajectory, times, joints, {})
        after = motion_peaks(after_traj.times, after_traj.joints, after_traj.tip_positions, limits)
        between = interpolated_peaks(after_traj, config.check_rate, limits)
        if after.within_limits and between.within_limits:
            break
        overshoot = max(speed_ratio(after, limits), speed_ratio(between, limits))
        tried.append(f"margin {margin:.3f}: {between.joint_speed:.3f} rad/s, {between.tool_speed:.3f} m/s")
        margin *= config.tighten / max(overshoot, 1.0)
    else:
        raise TimingError(f"retiming the {trajectory.planner} trajectory left it outside the limits as the arm "
                          f"plays it (peak joint and tool speed between samples at {config.check_rate:g} Hz; "
                          f"{'; '.join(tried)})")
    after_traj.metadata = {**trajectory.metadata, "retimed": {
        "by": "toppra", "margin": round(margin, 4), "checked_at_hz": config.check_rate,
        "duration_before": trajectory.duration, "duration_after": after_traj.duration,
        "peak_joint_speed_before": before.joint_speed, "peak_tool_speed_before": before.tool_speed,
        "peak_joint_speed_after": after.joint_speed, "peak_tool_speed_after": after.tool_speed,
        "success_before": bool(trajectory.success)}, **extra}
    return after_traj


def _clamp_to_ranges(trajectory: Trajectory, limits: ArmLimits,
                     config: RetimingConfig) -> tuple[Trajectory, float]:
    """The trajectory with its joints inside the ranges, and by how much (rad) they were outside.
    Position servos in MuJoCo (soft joint limits) overshoot a range end by a few 1e-5 rad; the
    arm's SDK accepts 0.1 deg past it. More than ``config.range_tolerance`` is not a matter of
    timing: ``TimingError``."""
    ranges = np.asarray(limits.joint_ranges)
    excess = float(max(np.max(ranges[:, 0] - trajectory.joints), np.max(trajectory.joints - ranges[:, 1]), 0.0))
    if excess == 0.0:
        return trajectory, 0.0
    if excess > config.range_tolerance:
        raise TimingError(f"the {trajectory.planner} trajectory leaves a joint range by {math.degrees(excess):.2f} deg; "
                          "retiming cannot change where the arm goes")
    joints = np.clip(trajectory.joints, ranges[:, 0], ranges[:, 1])
    clamped = _with_joints(trajectory, trajectory.times, joints, trajectory.metadata)
    clamped.success = trajectory.success or clamped.success
    return clamped, excess


# ---------------------------------------------------------------------------------- equal timing
def _arc_length(tips: np.ndarray, joints: np.ndarray, config: EqualTimingConfig) -> np.ndarray:
    """Cumulative arc length (m) along the samples: tool-tip distance plus the joint term."""
    step = (config.tip_arc_weight * np.linalg.norm(np.diff(tips, axis=0), axis=1)
            + config.joint_arc_weight * np.linalg.norm(np.diff(joints, axis=0), axis=1))
    return np.concatenate([[0.0], np.cumsum(step)])


def _tolerance_crossing(outside: np.ndarray, inside: np.ndarray, goal, radius: float,
                        iterations: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (and tool tip) on the joint-space segment outside -> inside where the tool
    tip is ``radius`` from the goal, by bisection on forward kinematics."""
    model = _model()
    data = mujoco.MjData(model)
    goal = np.asarray(goal, float)
    low, high = 0.0, 1.0
    tip = forward_kinematics(model, data, inside)[0]
    if np.linalg.norm(tip - goal) > radius:  # the inside sample lies in the inset ring: keep it
        return inside, tip
    for _ in range(iterations):
        middle = 0.5 * (low + high)
        tip = forward_kinematics(model, data, outside + middle * (inside - outside))[0]
        low, high = (middle, high) if np.linalg.norm(tip - goal) > radius else (low, middle)
    q = outside + high * (inside - outside)
    return q, forward_kinematics(model, data, q)[0]


def equal_timing(trajectory: Trajectory, arrival_time: float, duration: float, *,
                 tolerance: float = SUCCESS_TOLERANCE, limits: ArmLimits = XARM6_LIMITS,
                 config: EqualTimingConfig = EqualTimingConfig()) -> Trajectory:
    """The path of ``trajectory`` up to its first arrival at the goal (or its end), traversed with
    minimum-jerk progress along its arc length, arriving at ``arrival_time`` and held there until
    ``duration``, sampled at the trajectory's own period. Raises ``TimingError`` when the
    arrival time is too short for the path to stay within ``limits``."""
    if arrival_time <= 0 or duration < arrival_time:
        raise TimingError(f"need 0 < arrival_time <= duration, got arrival_time={arrival_time}, duration={duration}")
    period = sample_period(trajectory)
    arrival = first_arrival(trajectory, tolerance)
    end = len(trajectory) - 1 if arrival is None else arrival
    if end < 1:
        raise TimingError("the trajectory starts at the goal: there is no path to time")
    joints = trajectory.joints[:end + 1].copy()
    tips = trajectory.tip_positions[:end + 1].copy()
    if arrival is not None:
        # End the path where it enters the goal's tolerance (between the last sample outside and
        # the first inside), so that the timed path arrives at ``arrival_time`` and not earlier.
        joints[-1], tips[-1] = _tolerance_crossing(joints[-2], joints[-1], trajectory.scenario.goal,
                                                   tolerance - config.crossing_inset)
    arc = _arc_length(tips, joints, config)
    keep = np.concatenate([[True], np.diff(arc) > 1e-9])  # drop samples that do not move at all
    arc, joints = arc[keep], joints[keep]
    times = np.arange(int(round(duration / period)) + 1) * period
    if len(arc) >= 3:
        from scipy.interpolate import PchipInterpolator  # shape-preserving: no overshoot between samples

        along = PchipInterpolator(arc, joints, axis=0)
    else:
        def along(at: np.ndarray) -> np.ndarray:
            return np.column_stack([np.interp(at, arc, joints[:, j]) for j in range(6)])
    metadata = {**trajectory.metadata, "timing": {
        "law": "minimum-jerk", "arrival_time": float(arrival_time), "duration": float(duration),
        "arc_length": f"tool tip + {config.joint_arc_weight:g} m/rad of joint motion",
        "path_arc_length": float(arc[-1]), "source_duration": trajectory.duration,
        "source_arrival_time": None if arrival is None else float(trajectory.times[arrival] - trajectory.times[0])}}
    law_end = arrival_time
    for _ in range(3):
        progress = arc[-1] * minimum_jerk(np.clip(times / law_end, 0.0, 1.0))
        timed = _with_joints(trajectory, times, along(progress), metadata, tolerance)
        # Minimum jerk ends so slowly that a tip whose last stretch of arc is mostly joint motion
        # (a wrist still turning) enters the tolerance frames before the law ends: stretch the law
        # so that the tip enters it at arrival_time (the law's shape, hence the path, unchanged).
        entered = first_arrival(timed, tolerance) if arrival is not None else None
        if entered is None or entered == 0 or abs(times[entered] - arrival_time) <= period / 2:
            break
        law_end = min(duration, law_end * arrival_time / times[entered])
    timed.metadata["timing"]["law_end"] = float(law_end)
    peaks = motion_peaks(timed.times, timed.joints, timed.tip_positions, limits)
    if peaks.within_limits:  # and between the samples, as an arm would play it
        peaks = interpolated_peaks(timed, RetimingConfig().check_rate, limits)
    if not peaks.within_limits:
        ratio = speed_ratio(peaks, limits)
        raise TimingError(f"arrival in {arrival_time:.2f} s is too fast for this {trajectory.planner} path "
                          f"(peak joint speed {peaks.joint_speed:.2f} rad/s, tool-tip speed {peaks.tool_speed:.2f} m/s); "
                          f"it needs about {arrival_time * ratio:.2f} s or more", needed_time=arrival_time * ratio)
    return timed


def scaled_equal_timing(trajectory: Trajectory, arrival_time: float, duration: float, *,
                        tolerance: float = SUCCESS_TOLERANCE, limits: ArmLimits = XARM6_LIMITS,
                        config: EqualTimingConfig = EqualTimingConfig(), attempts: int = 8) -> tuple[Trajectory, float]:
    """``equal_timing`` at ``arrival_time``, or, for a path too long to be played within the
    limits by then, with the whole time law (arrival and hold) slowed by the least factor k that
    is; returns the timed trajectory and k (1 where the common time law was feasible).

    Slowing a time law uniformly leaves a time-weighted mean over the motion (legibility, with
    weights T - t) where it was, up to sampling: the slowed motion scores what the path would
    under the common law, so a path that only the arm's limits keep from arriving in time is
    still compared, and not left out of the comparison (``planners.compare``)."""
    scale = 1.0
    for _ in range(attempts):
        try:
            return equal_timing(trajectory, arrival_time * scale, duration * scale, tolerance=tolerance,
                                limits=limits, config=config), scale
        except TimingError as err:
            if err.needed_time is None:  # not a matter of speed: no slower law helps
                raise
            # The estimate assumes the peaks fall as 1/k; they fall more slowly where the law's
            # end is stretched onto a wrist still turning (held-out scene 10023: 3.30 rad/s at
            # k = 1, 3.20 at 1.05 and 1.1, within the limit at 1.15), so grow k by 3% at least.
            scale = max(scale * 1.03, err.needed_time / arrival_time * 1.01)
    raise TimingError(f"the {trajectory.planner} path could not be played within the limits at "
                      f"{arrival_time * scale:.2f} s after {attempts} attempts")
