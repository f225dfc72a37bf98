"""From a planned trajectory to what a participant watches: the study's timing, one clip length,
two colour assignments, and the checks every study clip passes before anyone sees it.

- Timing (``StudyDefinition.timing``): ``native`` keeps each planner's own timing, retimed
  with toppra (``robot.timing.retime_to_limits``) where it exceeds the real xArm6's limits;
  ``equal`` puts every planner's own path on one time law (``robot.timing.equal_timing``:
  minimum-jerk by arc length arriving at ``arrival_seconds``, then held). Either way the clip
  lasts ``clip_seconds``: a motion that ends earlier is held at its final pose.
- Colours: each motion is rendered twice, once per colour assignment. Which colour the goal
  wears in assignment 0 comes from the deployment's secret (an HMAC of the motion's identity),
  never from the public study file; assignment 1 exchanges the two colours.
- Checks: both objects stay visible until the arm arrives (colour pixel counts against the
  first frame, ``robot.clip_pixels``), and the clip's scene can tell a legible motion from a
  straight one (expert minus straight projected legibility, under the study's timing, at least
  ``ClipChecks.min_legibility_gap``).
"""

from __future__ import annotations

import hashlib
import hmac
from dataclasses import dataclass, field

import numpy as np

from robot.legibility import legibility_score
from robot.limits import XARM6_LIMITS, motion_peaks
from robot.render import OBJECT_PALETTE
from robot.trajectory import SUCCESS_TOLERANCE, Trajectory, first_arrival
from robot.viewpoint import Viewpoint
from study.definition import ClipChecks, StudyDefinition

COLOR_ASSIGNMENTS = (0, 1)


# ---------------------------------------------------------------------- colours
def assignment_colors(secret: bytes, motion_key: str, assignment: int) -> dict[str, str]:
    """The palette colours of goal and distraction in one colour assignment of one motion.
    Assignment 0's goal colour is one bit of HMAC-SHA256(secret, motion_key): unpredictable
    without the deployment's secret, the same for every build of that deployment."""
    if assignment not in COLOR_ASSIGNMENTS:
        raise ValueError(f"colour assignment must be one of {COLOR_ASSIGNMENTS}, got {assignment!r}")
    bit = hmac.new(secret, motion_key.encode(), hashlib.sha256).digest()[0] & 1
    names = sorted(OBJECT_PALETTE)
    goal = names[bit ^ assignment]
    return {"goal": goal, "distraction": names[1 - names.index(goal)]}


# ---------------------------------------------------------------------- timing
def held_to(trajectory: Trajectory, duration: float) -> Trajectory:
    """The trajectory lasting ``duration``: held at its final pose after it ends, cut where it is
    longer (the cut is recorded in the metadata)."""
    end = trajectory.times[0] + duration
    meta = dict(trajectory.metadata)
    keep = trajectory.times < end - 1e-9
    times, joints = trajectory.times[keep], trajectory.joints[keep]
    tips, quats = trajectory.tip_positions[keep], trajectory.tip_orientations[keep]
    if trajectory.times[-1] > end + 1e-9:
        meta["cut_at_clip_end"] = {"motion_seconds": trajectory.duration, "clip_seconds": duration}
        last_joints, last_tip = trajectory.joints_at(end), trajectory.tip_at(end)
        last_quat = quats[-1]
    else:
        last_joints, last_tip, last_quat = joints[-1], tips[-1], quats[-1]
    return Trajectory(np.append(times, end), np.vstack([joints, last_joints]), np.vstack([tips, last_tip]),
                      np.vstack([quats, last_quat]), trajectory.scenario, trajectory.planner, trajectory.success, meta)


def study_timed(trajectory: Trajectory, definition: StudyDefinition) -> Trajectory:
    """The motion as the study shows it: under the study's timing law, within the xArm6's
    limits, exactly ``clip_seconds`` long. The metadata says what was done (``study_timing``,
    ``native_peaks``; ``retimed`` or ``timing`` from ``robot.timing``)."""
    peaks = motion_peaks(trajectory.times, trajectory.joints, trajectory.tip_positions)
    info = {"study_timing": definition.timing, "native_duration": trajectory.duration,
            "native_peaks": {"joint_speed": peaks.joint_speed, "tool_speed": peaks.tool_speed,
                             "within_limits": peaks.within_limits}}
    from robot import timing  # robot/timing.py: toppra retiming and the equal time law

    if definition.timing == "equal":
        timed = timing.equal_timing(trajectory, definition.arrival_seconds, definition.clip_seconds)
    elif not peaks.within_limits:
        timed = timing.retime_to_limits(trajectory, XARM6_LIMITS)
    else:
        timed = trajectory
    timed = held_to(timed, definition.clip_seconds)
    timed.metadata = {**timed.metadata, **info}
    return timed


def clip_samples(trajectory: Trajectory, fps: int) -> Trajectory:
    """The trajectory at the clip's frame times (what the participant sees, frame by frame)."""
    n = max(2, int(round(trajectory.duration * fps)))
    times = trajectory.times[0] + np.arange(n) / fps
    index = np.searchsorted(trajectory.times, times, side="right") - 1
    quats = trajectory.tip_orientations[np.clip(index, 0, len(trajectory) - 1)]
    return Trajectory(times, trajectory.joints_at(times), trajectory.tip_at(times), quats, trajectory.scenario,
                      trajectory.planner, trajectory.success, trajectory.metadata)


# ---------------------------------------------------------------------- checks
@dataclass
class ClipCheck:
    """One clip's check: object visibility until arrival and its scene's legibility gap."""

    label: str  # for the researcher's report (never shown to participants)
    motion_key: str = ""  # ClipSpec.motion_key of the clip's motion
    visible_fraction: dict[str, float] = field(default_factory=dict)  # role -> smallest share of first-frame pixels
    hidden_at: float | None = None  # s: first frame an object is hidden before the arm arrives
    checked_until: float = 0.0  # s: end of the visibility window (arrival, or the clip's end)
    legibility_gap: float | None = None  # expert minus straight on the clip's scene and view (study clips)
    failures: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.failures

    def line(self) -> str:
        vis = ", ".join(f"{role} {share:.0%}" for role, share in self.visible_fraction.items())
        gap = "" if self.legibility_gap is None else f"; expert-vs-straight gap {self.legibility_gap:+.3f}"
        verdict = "ok" if self.passed else "FAILS: " + "; ".join(self.failures)
        return f"{self.label}: objects visible until {self.checked_until:.2f} s (min {vis}){gap} -> {verdict}"


def visibility_window(trajectory: Trajectory, viewpoint: Viewpoint, frame_times: np.ndarray,
                      checks: ClipChecks) -> int:
    """How many of the clip's frames lie before the arm arrives: the tool tip within
    ``arrival_radius`` of the goal as the observer sees it, or within the success tolerance."""
    tips = trajectory.tip_at(frame_times)
    goal = np.asarray(trajectory.scenario.goal)
    seen = np.linalg.norm(viewpoint.project(tips) - viewpoint.project(goal[None])[0], axis=1)
    arrived = (seen <= checks.arrival_radius) | (np.linalg.norm(tips - goal, axis=1) <= SUCCESS_TOLERANCE)
    hits = np.flatnonzero(arrived)
    return int(hits[0]) if len(hits) else len(frame_times)


def check_visibility(check: ClipCheck, counts: list[dict[str, int]], colors: dict[str, str],
                     frame_times: np.ndarray, window: int, checks: ClipChecks) -> None:
    """Fill ``check`` from per-frame colour pixel counts: an object is hidden in a frame where
    less than ``min_visible_fraction`` of its first-frame pixels show."""
    window = max(1, min(window, len(counts)))
    check.checked_until = float(frame_times[window - 1] - frame_times[0])
    for role in ("goal", "distraction"):
        colour = colors[role]
        first = counts[0][colour]
        if first == 0:
            check.visible_fraction[role] = 0.0
            check.failures.append(f"the {role} is not visible in the first frame")
            continue
        shares = np.array([c[colour] for c in counts[:window]], float) / first
        check.visible_fraction[role] = float(shares.min())
        hidden = np.flatnonzero(shares < checks.min_visible_fraction)
        if len(hidden):
            at = float(frame_times[hidden[0]] - frame_times[0])
            check.hidden_at = at if check.hidden_at is None else min(check.hidden_at, at)
            check.failures.append(f"the {role} is hidden at {at:.2f} s, before the arm arrives")


def clip_legibility(trajectory: Trajectory, fps: int) -> float:
    """Projected legibility to goal of the motion as the clip shows it: over its frames up to
    the first arrival at the goal (the whole clip where it never arrives). The time spent
    waiting at the goal would add the same to every planner that gets there."""
    samples = clip_samples(trajectory, fps)
    arrival = first_arrival(samples)
    return legibility_score(samples, until=arrival if arrival else None)


def legibility_gap(expert: Trajectory, straight: Trajectory, fps: int) -> float:
    """Expert minus straight projected legibility to goal, both as the study shows them."""
    return clip_legibility(expert, fps) - clip_legibility(straight, fps)
