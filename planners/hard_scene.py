"""How a planner passes the paper's hard scene: the distraction on the straight path to the goal
(``Scenario.on_the_way``), where a legible motion has to leave that path to tell the goals apart.

From the side the observer sees heights, so a legible reach rises over the distraction; from the
top it sees the table plane, so it swings around it. Measured on the tool tip up to its first
arrival within the success tolerance (the whole motion if it never arrives):

| metric | meaning |
|---|---|
| ``height_at_distraction`` | tip height (m) where the tip passes the distraction along the start-goal line |
| ``peak_height`` | highest tip point (m) |
| ``sideways_swing`` | largest distance (m) of the tip, in the table plane, from the start-goal line |
| ``rise_over_straight`` | ``height_at_distraction`` minus the straight reach's |
| ``swing_over_straight`` | ``sideways_swing`` minus the straight reach's |

``sideways_signed`` is the same largest distance with its side (+ to the left of the line, seen
from the start: +y on the hard scene), and ``legibility_to_goal_equal`` the path's legibility to
goal under equal timing (``planners.evaluate``): whether the shape it takes tells the observer.

``legible evaluate --hard-scene`` prints them per planner and view beside the targets of the
learned-planners issue: from the side at least 5 cm above the straight reach at the distraction,
from the top at least 5 cm sideways.

The hard scene is mirror-symmetric about the start-goal line, so from the top the two ways round
are equally good and a planner has to break the tie. The optimiser does (its path bends one way);
a policy trained on mirror-symmetric scenes is close to odd in the distraction's sideways offset,
so its swing there can shrink to nothing while it swings well a centimetre or two off the line.
``--hard-scene-offset`` measures those neighbours too (``Scenario.on_the_way(offset=...)``, the
distraction moved sideways), which tells a tie left unbroken from a path that does not swing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from planners.base import policy_of, supports
from planners.evaluate import EvaluationConfig, equal_timing_legibility
from robot.scenario import Scenario
from robot.trajectory import SUCCESS_TOLERANCE, Trajectory, first_arrival

RISE_TARGET = 0.05  # m above the straight reach where it passes the distraction (side view)
SWING_TARGET = 0.05  # m sideways of the start-goal line (top view)
HARD_SCENE_FIELDS = ["planner", "viewpoint", "distraction_offset", "height_at_distraction", "peak_height",
                     "sideways_swing", "sideways_signed", "rise_over_straight", "swing_over_straight",
                     "legibility_to_goal_equal", "target", "meets_target", "policy"]


def passing_metrics(trajectory: Trajectory, tolerance: float = SUCCESS_TOLERANCE) -> dict[str, float]:
    """Height at the distraction, peak height and sideways swing of the tip, unsigned and signed
    (see the module doc)."""
    arrival = first_arrival(trajectory, tolerance)
    tips = np.asarray(trajectory.tip_positions, float)[: None if arrival is None else arrival + 1]
    goal = np.asarray(trajectory.scenario.goal, float)
    distraction = np.asarray(trajectory.scenario.distraction, float)
    start = tips[0]
    line = goal[:2] - start[:2]
    length = float(np.linalg.norm(line))
    if length < 1e-9:
        raise ValueError("the tip starts above the goal: no start-goal line to measure from")
    axis = line / length
    normal = np.array([-axis[1], axis[0]])
    along = (tips[:, :2] - start[:2]) @ axis
    sideways = (tips[:, :2] - start[:2]) @ normal
    at = float((distraction[:2] - start[:2]) @ axis)
    crossing = np.flatnonzero((along[:-1] < at) & (along[1:] >= at))
    if len(crossing):
        k = int(crossing[0])
        w = (at - along[k]) / (along[k + 1] - along[k])
        height = float((1 - w) * tips[k, 2] + w * tips[k + 1, 2])
    else:  # never got that far along the line
        height = math.nan
    widest = int(np.argmax(np.abs(sideways)))
    return {"height_at_distraction": height, "peak_height": float(tips[:, 2].max()),
            "sideways_swing": float(abs(sideways[widest])), "sideways_signed": float(sideways[widest])}


def hard_scene_target(view: str, rise: float, swing: float) -> tuple[str, bool]:
    """The hard scene's target in ``view`` and whether a path meets it: from the side it rises
    ``RISE_TARGET`` over the straight reach where it passes the distraction (``rise``), from the
    top it swings ``SWING_TARGET`` sideways of the start-goal line (``swing``, unsigned). Other
    views have none."""
    if view == "side":
        return f"rise >= {RISE_TARGET * 100:.0f} cm", rise >= RISE_TARGET
    if view == "top":
        return f"swing >= {SWING_TARGET * 100:.0f} cm", swing >= SWING_TARGET
    return "-", False


def hard_scene_rows(planners: Mapping[str, Any], straight: Any, viewpoints: tuple[str, ...] = ("side", "top"),
                    offsets: tuple[float, ...] = (0.0,),
                    config: EvaluationConfig = EvaluationConfig()) -> list[dict[str, Any]]:
    """One row per planner, view and distraction offset on ``Scenario.on_the_way(view,
    offset=...)`` (offset 0: the hard scene itself), each beside the straight reach ``straight``
    on the same scene, its legibility under ``config``'s equal timing. The targets are the hard
    scene's; at an offset they read as a diagnostic."""
    rows = []
    for view in viewpoints:
        for offset in offsets:
            scenario = Scenario.on_the_way(view, offset=offset)
            reference = passing_metrics(straight.plan(scenario))
            for name, planner in planners.items():
                if not supports(planner, scenario.viewpoint):
                    continue
                trajectory = planner.plan(scenario)
                metrics = passing_metrics(trajectory)
                legibility = equal_timing_legibility(trajectory, scenario.viewpoint, config)
                rise = metrics["height_at_distraction"] - reference["height_at_distraction"]
                swing = metrics["sideways_swing"] - reference["sideways_swing"]
                target, met = hard_scene_target(view, rise, metrics["sideways_swing"])
                rows.append({"planner": name, "viewpoint": view, "distraction_offset": float(offset), **metrics,
                             "rise_over_straight": rise, "swing_over_straight": swing,
                             "legibility_to_goal_equal": legibility["legibility_to_goal_equal"],
                             "target": target, "meets_target": bool(met), "policy": policy_of(planner)})
    return rows


def hard_scene_table(rows: list[dict[str, Any]]):
    from rich.table import Table

    def number(value: float, sign: str = "") -> str:
        return "-" if math.isnan(value) else f"{value:{sign}.3f}"

    table = Table(title="The paper's hard scene (the distraction on the straight path; tool tip until its first arrival)")
    for column in ("planner", "view", "offset (m)", "height at distraction (m)", "peak height (m)", "sideways (m)",
                   "rise over straight (m)", "to goal eq.", "target", "met"):
        table.add_column(column, justify="left" if column in ("planner", "view", "target") else "right")
    for r in rows:
        table.add_row(r["planner"], r["viewpoint"], f"{r['distraction_offset']:+.3f}",
                      number(r["height_at_distraction"]), number(r["peak_height"]), number(r["sideways_signed"], "+"),
                      number(r["rise_over_straight"], "+"), number(r["legibility_to_goal_equal"]), r["target"],
                      "yes" if r["meets_target"] else "no")
    return table
