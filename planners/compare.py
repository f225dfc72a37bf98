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

Each row also records the trained policy it ran (``policy``: the seeds of one planner share its
name). A planner's episodes in one file that ran more than one policy (CSVs of two seeds joined)
are refused rather than paired as one planner; each side's policy is in the comparison.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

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


def paired_comparison(rows: Sequence[dict[str, str]], planner: str, reference_rows: Sequence[dict[str, str]],
                      reference: str, metric: str = DEFAULT_METRIC) -> list[dict[str, Any]]:
    """Per viewpoint (in the order the planner's rows have them), ``planner`` minus ``reference``
    on ``metric`` over the scenes both were evaluated on (``COMPARISON_FIELDS``)."""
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
    out = []
    for view in dict.fromkeys(key[0] for key in ours):
        keys = [key for key in shared if key[0] == view]
        keys = [k for k in keys if not (math.isnan(_value(ours[k], metric)) or math.isnan(_value(theirs[k], metric)))]
        pairs = [(_value(ours[k], metric), _value(theirs[k], metric)) for k in keys]
        slowed = sum(_slowed(ours[k]) or _slowed(theirs[k]) for k in keys) if metric.endswith("_equal") else 0
        differences = [a - b for a, b in pairs]
        n = len(differences)
        mean = sum(differences) / n if n else math.nan
        spread = math.sqrt(sum((d - mean) ** 2 for d in differences) / (n - 1)) if n > 1 else math.nan
        episodes = [row for key, row in ours.items() if key[0] == view]
        out.append({
            "planner": planner, "reference": reference, "viewpoint": view, "metric": metric, "pairs": n,
            "unpaired": len(episodes) - n, "slowed": slowed,
            "planner_mean": sum(a for a, _ in pairs) / n if n else math.nan,
            "reference_mean": sum(b for _, b in pairs) / n if n else math.nan,
            "difference": mean, "standard_error": spread / math.sqrt(n) if n > 1 else math.nan,
            "success_rate": sum(row["success"] == "True" for row in episodes) / len(episodes),
            **policies,
        })
    return out
