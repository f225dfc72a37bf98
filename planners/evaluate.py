"""``legible evaluate``: every planner in every viewpoint over held-out seeded scenarios.

Scenarios are ``Scenario.sample(seed, viewpoint=...)`` with seeds from ``EvaluationConfig.seed_base``
(10 000) upwards, disjoint from the demonstrations' seeds (0-59) and from SAC training. Each
planner plans for the scenario's (true) viewpoint; RL-Mix is built to tell its policy the other
one, while every metric here uses the true viewpoint - the one the clip is filmed from.

Metrics per episode (one CSV row each; the summary averages them per planner and viewpoint and
names the policy its episodes ran):

- ``success``: the tool tip came within the success tolerance (``robot.trajectory.SUCCESS_TOLERANCE``, 2 cm) of the
  goal; ``success_10cm``: within 10 cm (the paper's code's threshold);
- ``time_to_goal``: first time within the tolerance (s; empty when never);
- ``path_length``: tool-tip path length (m);
- ``min_projected_distraction``: smallest distance tool tip - distraction in the view plane (m);
- ``legibility``: viewpoint-projected Dragan legibility (``robot.legibility.legibility_score``);
  ``legibility_to_goal``: the same up to the first arrival;
- ``peak_joint_speed`` (rad/s), ``peak_tool_speed`` (m/s), ``within_limits``: of the trajectory
  evaluated, which ``make_planner`` has held to the xArm6's limits; ``retimed``: whether the
  planner's own motion exceeded them and was retimed, ``native_peak_joint_speed`` and
  ``native_peak_tool_speed`` the planner's own peaks before that;
- ``legibility_equal``, ``legibility_to_goal_equal``: the same two legibility figures with the
  planner's path played under one common time law (``robot.timing.equal_timing``: minimum-jerk
  arrival at ``EvaluationConfig.equal_arrival_time`` = 2.4 s, the expert's, held to the 4 s
  episode). The native figure minus the equal-timing one is what the planner's speed adds; the
  equal-timing figure compares paths alone. A path too long to be played within the limits in
  that time is played under the same law slowed as a whole (arrival and hold) by the least
  factor that is, ``equal_time_scale`` (1 where the common law was feasible;
  ``robot.timing.scaled_equal_timing``): a time-weighted score does not change when its time
  law is slowed uniformly, so the figure is still the path's, and the path is compared rather
  than left out (before session 22 these were empty: 2-20 of 100 scenes a view for some SAC
  policies). ``equal_arrival_time``: the common arrival time (s), so that
  ``legible compare`` can refuse to pair equal-timing figures taken at different ones.
- ``policy``: the trained policy a learned planner ran (``planners.base.policy_of``: SAC's
  policy.zip, BC's model folder, relative to the repository), empty for the expert and the
  straight reach: the seeds of one planner share its name, and this tells them apart.
- ``error``: empty, or why the planner gave no motion the arm can make (``robot.timing.TimingError``,
  say a path that leaves a joint range). Such an episode counts as a failure in the success rates,
  its other metrics are empty, and the summary's ``failed_episodes`` counts it; the run goes on.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planners.base import make_planner, policy_of, supports
from planners.registry import PLANNER_NAMES
from robot.legibility import legibility_score
from robot.limits import XARM6_LIMITS, motion_peaks
from robot.scenario import Scenario
from robot.timing import TimingError
from robot.trajectory import PAPER_SUCCESS_TOLERANCE, SUCCESS_TOLERANCE, Trajectory, first_arrival
from robot.viewpoint import Viewpoint

ROW_FIELDS = ("planner", "viewpoint", "seed", "success", "success_10cm", "time_to_goal", "path_length",
              "min_projected_distraction", "legibility", "legibility_to_goal", "legibility_equal",
              "legibility_to_goal_equal", "peak_joint_speed", "peak_tool_speed", "within_limits", "retimed",
              "native_peak_joint_speed", "native_peak_tool_speed", "final_distance", "plan_seconds",
              "equal_arrival_time", "equal_time_scale", "policy", "error")
SUMMARY_FIELDS = ("planner", "viewpoint", "episodes", "success_rate", "success_rate_10cm", "time_to_goal",
                  "path_length", "min_projected_distraction", "legibility", "legibility_to_goal",
                  "legibility_equal", "legibility_to_goal_equal", "peak_joint_speed", "peak_tool_speed",
                  "within_limits_rate", "retimed_rate", "native_peak_joint_speed", "native_peak_tool_speed",
                  "failed_episodes", "equal_slowed_episodes", "policy")
# What an episode measures of its motion (empty in the row of an episode that has none): the
# summary's means and its peaks.
MEANS = ("time_to_goal", "path_length", "min_projected_distraction", "legibility", "legibility_to_goal",
         "legibility_equal", "legibility_to_goal_equal")
PEAKS = ("peak_joint_speed", "peak_tool_speed", "native_peak_joint_speed", "native_peak_tool_speed")


@dataclass(frozen=True)
class EvaluationConfig:
    episodes: int = 20
    planners: tuple[str, ...] = PLANNER_NAMES
    viewpoints: tuple[str, ...] = ("side", "top")
    seed_base: int = 10_000  # held out: demos use 0-59, the SAC evaluation its own range
    success_tolerance: float = SUCCESS_TOLERANCE
    paper_tolerance: float = PAPER_SUCCESS_TOLERANCE
    # Equal timing: every path arrives when the expert's does (3 s of minimum-jerk motion reach
    # within 2 cm at about 2.4 s) and is held to the end of the 4 s episode.
    equal_arrival_time: float = 2.4
    equal_duration: float = 4.0

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise ValueError(f"episodes must be at least 1, got {self.episodes}")
        if not 0 < self.equal_arrival_time <= self.equal_duration:
            raise ValueError(f"need 0 < equal_arrival_time <= equal_duration, got {self.equal_arrival_time} "
                             f"and {self.equal_duration}")


@dataclass
class EvaluationResult:
    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    skipped: dict[str, str] = field(default_factory=dict)  # planner -> why it could not be loaded


def episode_metrics(trajectory: Trajectory, viewpoint: Viewpoint,
                    config: EvaluationConfig = EvaluationConfig()) -> dict[str, Any]:
    tips = trajectory.tip_positions
    goal, distraction = np.asarray(trajectory.scenario.goal), np.asarray(trajectory.scenario.distraction)
    distance = np.linalg.norm(tips - goal, axis=1)
    hits = np.flatnonzero(distance <= config.success_tolerance)
    return {
        "success": bool(len(hits)),
        "success_10cm": bool(distance.min() <= config.paper_tolerance),
        "time_to_goal": float(trajectory.times[hits[0]] - trajectory.times[0]) if len(hits) else math.nan,
        "path_length": float(np.sum(np.linalg.norm(np.diff(tips, axis=0), axis=1))),
        "min_projected_distraction": float(np.min(viewpoint.projected_distance(tips, distraction))),
        "legibility": legibility_score(trajectory, viewpoint),
        "legibility_to_goal": legibility_until_arrival(trajectory, viewpoint, int(hits[0]) if len(hits) else None),
        **equal_timing_legibility(trajectory, viewpoint, config),
        **speed_metrics(trajectory),
        "final_distance": float(distance[-1]),
        "error": "",
    }


def failed_episode_metrics(error: str) -> dict[str, Any]:
    """The row of an episode whose planner gave no motion the arm can make: unsuccessful, every
    measured quantity empty, and why."""
    return {"success": False, "success_10cm": False,
            **dict.fromkeys((*MEANS, *PEAKS, "final_distance", "equal_time_scale"), math.nan),
            "within_limits": False, "retimed": False, "error": error}


def speed_metrics(trajectory: Trajectory) -> dict[str, Any]:
    """Peaks of the trajectory evaluated, and of the planner's own motion before any retiming."""
    peaks = motion_peaks(trajectory.times, trajectory.joints, trajectory.tip_positions, XARM6_LIMITS)
    retimed = trajectory.metadata.get("retimed") or {}
    return {"peak_joint_speed": peaks.joint_speed, "peak_tool_speed": peaks.tool_speed,
            "within_limits": peaks.within_limits, "retimed": bool(retimed),
            "native_peak_joint_speed": float(retimed.get("peak_joint_speed_before", peaks.joint_speed)),
            "native_peak_tool_speed": float(retimed.get("peak_tool_speed_before", peaks.tool_speed))}


def equal_timing_legibility(trajectory: Trajectory, viewpoint: Viewpoint, config: EvaluationConfig) -> dict[str, float]:
    """Legibility (whole, and to goal) of the planner's path under the common time law, slowed as
    a whole where the path cannot be played within the limits by the common arrival time
    (``equal_time_scale``); NaN where no time law plays it (say, it leaves a joint range)."""
    from robot.timing import scaled_equal_timing

    try:
        timed, scale = scaled_equal_timing(trajectory, config.equal_arrival_time, config.equal_duration,
                                           tolerance=config.success_tolerance)
    except TimingError:
        return {"legibility_equal": math.nan, "legibility_to_goal_equal": math.nan, "equal_time_scale": math.nan}
    return {"equal_time_scale": scale, "legibility_equal": legibility_score(timed, viewpoint),
            "legibility_to_goal_equal": legibility_until_arrival(
                timed, viewpoint, first_arrival(timed, config.success_tolerance))}


def legibility_until_arrival(trajectory: Trajectory, viewpoint: Viewpoint, arrival: int | None) -> float:
    """Legibility of the motion up to its first arrival at the goal (T = arrival time), NaN if it
    never arrives. The full-episode score counts the time spent waiting at the goal, which
    favours fast planners; this one asks only how early *during the motion* the goal is clear."""
    if arrival is None or arrival < 1:
        return math.nan
    return legibility_score(trajectory, viewpoint, until=arrival)


def evaluation_scenarios(config: EvaluationConfig) -> list[Scenario]:
    return [Scenario.sample(config.seed_base + i, viewpoint=Viewpoint.parse(view))
            for view in config.viewpoints for i in range(config.episodes)]


def load_planners(names: Sequence[str], factory: Callable[[str], Any] = make_planner) -> tuple[dict[str, Any], dict[str, str]]:
    """Build each planner; one that fails to load is skipped with the reason."""
    loaded, skipped = {}, {}
    for name in names:
        try:
            loaded[name] = factory(name)
        except Exception as err:  # missing artefacts, missing optional module, corrupt files
            skipped[name] = f"{type(err).__name__}: {err}"
    return loaded, skipped


def evaluate(config: EvaluationConfig = EvaluationConfig(), planners: dict[str, Any] | None = None,
             progress: bool = True) -> EvaluationResult:
    skipped: dict[str, str] = {}
    if planners is None:
        planners, skipped = load_planners(config.planners)
    scenarios = evaluation_scenarios(config)
    jobs = [(name, s) for name in planners for s in scenarios]
    rows = []
    iterator: Any = jobs
    if progress:
        from robot.progress import track

        iterator = track(jobs, "evaluating", unit="episode")
    policies = {name: policy_of(planner) for name, planner in planners.items()}
    for name, scenario in iterator:
        if not supports(planners[name], scenario.viewpoint):
            skipped.setdefault(name, f"not defined for viewpoint {scenario.viewpoint.label}")
            continue
        started = time.perf_counter()
        try:
            trajectory = planners[name].plan(scenario)
        except TimingError as err:  # no motion within the arm's limits: the planner's failure, not the run's
            trajectory, metrics = None, failed_episode_metrics(f"{type(err).__name__}: {err}")
        seconds = time.perf_counter() - started
        if trajectory is not None:
            metrics = episode_metrics(trajectory, scenario.viewpoint, config)
        rows.append({"planner": name, "viewpoint": scenario.viewpoint.label, "seed": scenario.seed,
                     **metrics, "plan_seconds": seconds, "equal_arrival_time": config.equal_arrival_time,
                     "policy": policies[name]})
    return EvaluationResult(rows, summarise(rows), skipped)


def summarise(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per planner and viewpoint: rates and means; speed peaks are the largest over the episodes.
    An episode without a motion (``error``) counts in the success rates, as a failure, and nowhere else."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["planner"], row["viewpoint"]), []).append(row)
    summary = []
    for (planner, view), group in groups.items():
        def column(name: str, group: list = group) -> list:
            return [r[name] for r in group]

        measured = [r for r in group if not r.get("error")]

        def mean(name: str, group: list = measured) -> float:
            return nanmean([float(r[name]) for r in group])

        def peak(name: str, group: list = measured) -> float:
            return float(np.max([r[name] for r in group])) if group else math.nan

        summary.append({
            "planner": planner, "viewpoint": view, "episodes": len(group),
            "success_rate": float(np.mean(column("success"))),
            "success_rate_10cm": float(np.mean(column("success_10cm"))),
            **{name: mean(name) for name in MEANS},
            **{name: peak(name) for name in PEAKS},
            "within_limits_rate": mean("within_limits"),
            "retimed_rate": mean("retimed"),
            "failed_episodes": len(group) - len(measured),
            # paths played under the common time law slowed as a whole (``equal_time_scale``)
            "equal_slowed_episodes": sum(float(r.get("equal_time_scale", 1.0)) > 1.0 for r in measured),
            "policy": "; ".join(sorted({r.get("policy") or "" for r in group} - {""})),
        })
    return summary


def nanmean(values: Sequence[float]) -> float:
    """The mean of the values that are not NaN (NaN where none is)."""
    values = [v for v in values if not math.isnan(v)]
    return float(np.mean(values)) if values else math.nan


def write_csv(rows: Sequence[dict[str, Any]], path: str | Path, fields: Sequence[str]) -> Path:
    from robot.files import atomic_write

    path = Path(path)

    def write(f) -> None:
        import io

        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=list(fields), extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if isinstance(v, float) and math.isnan(v) else
                                 round(v, 5) if isinstance(v, float) else v) for k, v in row.items()})
        f.write(text.getvalue().encode())

    atomic_write(path, write)
    return path


def summary_table(summary: Sequence[dict[str, Any]]):
    """A rich Table of the summary: native and equal-timing legibility side by side, then speed."""
    from rich.table import Table

    def number(value: float, digits: int = 3) -> str:
        return "-" if math.isnan(value) else f"{value:.{digits}f}"

    def percent(value: float) -> str:
        return "-" if math.isnan(value) else f"{100 * value:.0f}%"

    table = Table(title="Planners on held-out scenarios (metrics in the true viewpoint; "
                        "eq. = every path on one minimum-jerk time law, slowed = on it slowed for the limits; "
                        "failed = no motion within the limits)")
    for column in ("planner", "view", "n", "succ 2cm", "succ 10cm", "t goal s", "path m", "min proj d m", "legib.",
                   "legib. eq.", "to goal", "to goal eq.", "max q' rad/s", "max tip m/s", "in limits", "retimed",
                   "slowed", "failed"):
        table.add_column(column, justify="left" if column in ("planner", "view") else "right",
                         no_wrap=column in ("planner", "view"))
    for s in summary:
        table.add_row(s["planner"], s["viewpoint"], str(s["episodes"]), percent(s["success_rate"]),
                      percent(s["success_rate_10cm"]), number(s["time_to_goal"], 2), number(s["path_length"]),
                      number(s["min_projected_distraction"]), number(s["legibility"]), number(s["legibility_equal"]),
                      number(s["legibility_to_goal"]), number(s["legibility_to_goal_equal"]),
                      number(s["peak_joint_speed"], 2), number(s["peak_tool_speed"], 2),
                      percent(s["within_limits_rate"]), percent(s["retimed_rate"]), str(s["equal_slowed_episodes"]),
                      str(s["failed_episodes"]))
    return table
