"""``legible compare``: one planner against another on the same held-out scenes, episode by episode.

``legible evaluate`` draws its scenes from fixed seeds (10 000 upwards per viewpoint), so two of
its per-episode CSVs, from the same run or from runs sessions apart, hold the same scenes. Pairing
the episodes by (viewpoint, scene seed) takes the scenes' spread out of a comparison: per-scene
legibility to goal spreads 0.02-0.03 around a planner's mean, while the paired difference of two
close planners spreads a tenth of that, so a gap of 0.005 is many standard errors where two
unpaired means could not tell it from noise.

Per viewpoint, ``paired_comparison`` gives the pairs' count, each planner's mean over the pairs,
the mean difference (planner minus reference) and its standard error, and the planner's success
rate over all its episodes there. An episode whose metric is empty on either side (it never
arrived, or had no motion within the limits) is left out of the pairs and counted. For an
equal-timing metric, ``slowed`` counts the pairs where either side's path was played under the
common time law slowed as a whole (``equal_time_scale`` > 1: too long for the limits at the
common arrival time; ``planners.evaluate``); CSVs from before session 22 left those empty instead.

An equal-timing metric (``*_equal``) depends on the common arrival time the paths were played at
(``legible evaluate --arrival-time``), which each row records as ``equal_arrival_time``: two
evaluations taken at different ones are refused, not paired. A CSV written before that column
existed has no record of it and is paired as it is.

``scene_breakdown`` splits each view's pairs into equal shares by a quantity of the scene (say,
the goal's x), the scenes drawn again from their seeds: where a planner gains or loses.

Each row also records the trained policy it ran (``policy``: the seeds of one planner share its
name). A planner's episodes in one file that ran more than one policy (CSVs of two seeds joined)
are refused rather than paired as one planner; each side's policy is in the comparison.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from robot.scenario import Scenario
from robot.viewpoint import Viewpoint

PAIRING = ("viewpoint", "seed")
DEFAULT_METRIC = "legibility_to_goal_equal"
COMPARISON_FIELDS = ("planner", "reference", "viewpoint", "metric", "pairs", "unpaired", "slowed", "planner_mean",
                     "reference_mean", "difference", "standard_error", "success_rate", "planner_policy",
                     "reference_policy")


class ComparisonError(ValueError):
    """Two evaluations that cannot be compared as asked (with what to give instead)."""


def read_evaluation(path: str | Path) -> list[dict[str, str]]:
    """The rows of a ``legible evaluate`` per-episode CSV."""
    path = Path(path)
    if not path.is_file():
        raise ComparisonError(f"{path} does not exist: give a per-episode CSV that `legible evaluate --out` wrote")
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [name for name in ("planner", *PAIRING, "success") if name not in (reader.fieldnames or ())]
        if missing:
            raise ComparisonError(f"{path} is not a per-episode evaluation (no {', '.join(missing)} column; a "
                                  "*_summary.csv holds means only)")
        return list(reader)


def _value(row: dict[str, str], metric: str) -> float:
    try:
        return float(row[metric])
    except (TypeError, ValueError):  # empty: never arrived, or no motion within the limits
        return math.nan


def _slowed(row: dict[str, str]) -> bool:
    """Whether the row's path was played under the common time law slowed (``equal_time_scale``)."""
    try:
        return float(row.get("equal_time_scale") or 1.0) > 1.0
    except ValueError:
        return False


def _arrival_times(scenes: dict[tuple[str, str], dict[str, str]]) -> set[float]:
    return {float(row["equal_arrival_time"]) for row in scenes.values() if row.get("equal_arrival_time")}


def _policy(scenes: dict[tuple[str, str], dict[str, str]], planner: str, where: str) -> str:
    """The one policy ``planner``'s episodes in ``where`` ran ("" for code alone, or a CSV written
    before rows recorded it); refused where they ran several."""
    policies = sorted({row.get("policy") or "" for row in scenes.values()})
    if len(policies) > 1:
        raise ComparisonError(f"{where} holds {planner} episodes of {len(policies)} policies "
                              f"({', '.join(p or 'none recorded' for p in policies)}): compare one evaluation run per file")
    return policies[0]


def _by_scene(rows: Sequence[dict[str, str]], planner: str, where: str) -> dict[tuple[str, str], dict[str, str]]:
    scenes: dict[tuple[str, str], dict[str, str]] = {}
    for row in rows:
        if row["planner"] != planner:
            continue
        key = (row["viewpoint"], row["seed"])
        if key in scenes:
            raise ComparisonError(f"{where} holds {planner} twice for scene {key[1]} in view {key[0]}: pairing needs "
                                  "one episode per scene (one `legible evaluate` run per file)")
        scenes[key] = row
    if not scenes:
        present = sorted({row["planner"] for row in rows})
        raise ComparisonError(f"{where} has no {planner} episodes (it holds: {', '.join(present) or 'none'})")
    return scenes


def _sides(rows: Sequence[dict[str, str]], planner: str, reference_rows: Sequence[dict[str, str]], reference: str,
           metric: str) -> tuple[dict, dict, list[tuple[str, str]], dict[str, str]]:
    """Each side's episodes by scene, the scenes both hold, and each side's policy; refused (with
    what to give instead) where the two cannot be paired on ``metric``."""
    for name, table in (("the evaluation", rows), ("the reference evaluation", reference_rows)):
        if table and metric not in table[0]:
            raise ComparisonError(f"{name} has no {metric} column")
    ours = _by_scene(rows, planner, "the evaluation")
    theirs = _by_scene(reference_rows, reference, "the reference evaluation")
    if metric.endswith("_equal"):
        mine, other = _arrival_times(ours), _arrival_times(theirs)
        if mine and other and mine != other:
            def seconds(times: set[float]) -> str:
                return " and ".join(f"{t:g} s" for t in sorted(times))

            raise ComparisonError(f"{metric} of {planner} was measured with the paths arriving at {seconds(mine)}, "
                                  f"of {reference} at {seconds(other)}: evaluate both with the same --arrival-time")
    policies = {"planner_policy": _policy(ours, planner, "the evaluation"),
                "reference_policy": _policy(theirs, reference, "the reference evaluation")}
    shared = [key for key in ours if key in theirs]
    if not shared:
        raise ComparisonError(f"{planner} and {reference} share no scene: evaluate both with the same viewpoints "
                              "(the scenes follow from the episode index, so the same --episodes or more)")
    return ours, theirs, shared, policies


def _measured(keys: Sequence[tuple[str, str]], ours: dict, theirs: dict, metric: str) -> list[tuple[str, str]]:
    """The scenes among ``keys`` where both sides have the metric."""
    return [k for k in keys if not (math.isnan(_value(ours[k], metric)) or math.isnan(_value(theirs[k], metric)))]


def _mean_and_error(differences: Sequence[float]) -> tuple[float, float]:
    n = len(differences)
    mean = sum(differences) / n if n else math.nan
    spread = math.sqrt(sum((d - mean) ** 2 for d in differences) / (n - 1)) if n > 1 else math.nan
    return mean, spread / math.sqrt(n) if n > 1 else math.nan


def paired_comparison(rows: Sequence[dict[str, str]], planner: str, reference_rows: Sequence[dict[str, str]],
                      reference: str, metric: str = DEFAULT_METRIC) -> list[dict[str, Any]]:
    """Per viewpoint (in the order the planner's rows have them), ``planner`` minus ``reference``
    on ``metric`` over the scenes both were evaluated on (``COMPARISON_FIELDS``)."""
    ours, theirs, shared, policies = _sides(rows, planner, reference_rows, reference, metric)
    out = []
    for view in dict.fromkeys(key[0] for key in ours):
        keys = _measured([key for key in shared if key[0] == view], ours, theirs, metric)
        pairs = [(_value(ours[k], metric), _value(theirs[k], metric)) for k in keys]
        slowed = sum(_slowed(ours[k]) or _slowed(theirs[k]) for k in keys) if metric.endswith("_equal") else 0
        n = len(pairs)
        mean, error = _mean_and_error([a - b for a, b in pairs])
        episodes = [row for key, row in ours.items() if key[0] == view]
        out.append({
            "planner": planner, "reference": reference, "viewpoint": view, "metric": metric, "pairs": n,
            "unpaired": len(episodes) - n, "slowed": slowed,
            "planner_mean": sum(a for a, _ in pairs) / n if n else math.nan,
            "reference_mean": sum(b for _, b in pairs) / n if n else math.nan,
            "difference": mean, "standard_error": error,
            "success_rate": sum(row["success"] == "True" for row in episodes) / len(episodes),
            **policies,
        })
    return out


@lru_cache(maxsize=1)
def _start_tip() -> np.ndarray:
    """The tool tip at the start pose every planner begins from (``robot.model.START_QPOS``)."""
    import mujoco

    from robot.model import START_QPOS, forward_kinematics, load_model

    model = load_model()
    return np.asarray(forward_kinematics(model, mujoco.MjData(model), START_QPOS)[0])


def _scene_quantities(scenario: Scenario) -> dict[str, float]:
    goal, distraction = np.asarray(scenario.goal), np.asarray(scenario.distraction)
    start = _start_tip()
    return {"goal_x": float(goal[0]), "goal_y": float(goal[1]),
            "distraction_x": float(distraction[0]), "distraction_y": float(distraction[1]),
            "goal_distance": float(np.linalg.norm(goal - start)),
            "separation": float(scenario.viewpoint.projected_distance(goal[None], distraction)[0]),
            "goal_distance_in_view": float(scenario.viewpoint.projected_distance(goal[None], start)[0])}


SCENE_QUANTITIES = ("goal_x", "goal_y", "distraction_x", "distraction_y", "goal_distance", "separation",
                    "goal_distance_in_view")  # the keys of _scene_quantities
BREAKDOWN_FIELDS = ("planner", "reference", "viewpoint", "metric", "by", "low", "high", "pairs", "difference",
                    "standard_error")


def scene_breakdown(rows: Sequence[dict[str, str]], planner: str, reference_rows: Sequence[dict[str, str]],
                    reference: str, by: str, bins: int = 3, metric: str = DEFAULT_METRIC) -> list[dict[str, Any]]:
    """The paired differences of ``paired_comparison`` per viewpoint, split into ``bins`` equal
    shares of the scenes by a quantity of the scene (``SCENE_QUANTITIES``: goal and distraction
    coordinates, the goal's distance from the start's tool tip, in 3-D and in the view's plane,
    the goal-distraction separation in the view's plane), each with its mean and SE: where a
    planner gains or loses. The scenes are drawn again from their seeds, as ``legible evaluate``
    drew them (``planners.evaluate.evaluation_scenarios``)."""
    if by not in SCENE_QUANTITIES:
        raise ComparisonError(f"cannot break down by {by!r}: choose one of {', '.join(SCENE_QUANTITIES)}")
    if bins < 1:
        raise ComparisonError(f"need at least one bin, got {bins}")
    ours, theirs, shared, _ = _sides(rows, planner, reference_rows, reference, metric)
    out = []
    for view in dict.fromkeys(key[0] for key in ours):
        keys = _measured([key for key in shared if key[0] == view], ours, theirs, metric)
        scenes = []
        for key in keys:
            try:
                scenario = Scenario.sample(int(key[1]), viewpoint=Viewpoint.parse(view))
            except ValueError as err:
                raise ComparisonError(f"scene {key[1]} in view {view!r} cannot be drawn again: {err}") from None
            scenes.append((_scene_quantities(scenario)[by], _value(ours[key], metric) - _value(theirs[key], metric)))
        scenes.sort()
        for i in range(min(bins, len(scenes))):
            share = scenes[i * len(scenes) // bins:(i + 1) * len(scenes) // bins]
            if not share:
                continue
            mean, error = _mean_and_error([d for _, d in share])
            out.append({"planner": planner, "reference": reference, "viewpoint": view, "metric": metric, "by": by,
                        "low": share[0][0], "high": share[-1][0], "pairs": len(share), "difference": mean,
                        "standard_error": error})
    return out
