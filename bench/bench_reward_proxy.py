"""How well the progress legibility term's integral stands for legibility under equal timing.

The env's ``legibility_progress_weight`` term pays, over an episode, W times
``robot.legibility.progress_legibility`` of the path (docs/planners.md, "Legibility-aware rewards
for SAC"). This script plans held-out scenes (seeds 10000+, as ``legible evaluate``) with several
planners and prints, per planner and view, the mean equal-timing legibility to the goal, the mean
progress integral up to the first arrival under each of the term's rules
(``robot.reward.PROGRESS_RULES``), the mean path length, and for each rule the correlation of the
two figures over every path and within each planner and view, and how far the integral lies from
legibility - 0.5; then, against the expert scene by scene, how much more or less legible each
planner is and how much more or less its integral pays, and how often the two agree on which of
the two paths is the more legible (a reward can correlate well over all paths and still rank a
policy's paths above the expert's when the score ranks them below; docs/planners.md quotes the
figures).

    .venv/bin/python bench/bench_reward_proxy.py [--episodes 20] [-p expert -p sac ...]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections import defaultdict
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

DEFAULT_PLANNERS = ("straight", "expert", "bc", "sac", "sac-legible", "rlmix-legible")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=20, help="held-out scenes per view")
    parser.add_argument("-p", "--planner", action="append", help=f"planners (default {', '.join(DEFAULT_PLANNERS)})")
    args = parser.parse_args()

    from planners.evaluate import EvaluationConfig, episode_metrics, evaluation_scenarios, load_planners
    from robot.legibility import progress_legibility
    from robot.reward import PROGRESS_RULES
    from robot.trajectory import first_arrival

    config = EvaluationConfig(episodes=args.episodes)
    planners, skipped = load_planners(args.planner or DEFAULT_PLANNERS)
    for name, why in skipped.items():
        print(f"skipped {name}: {why}")
    groups: dict[tuple[str, str], list[list[float]]] = defaultdict(list)
    by_scene: dict[tuple[str, str], dict[int | None, list[float]]] = defaultdict(dict)
    for scenario in evaluation_scenarios(config):
        for name, planner in planners.items():
            trajectory = planner.plan(scenario)
            metrics = episode_metrics(trajectory, scenario.viewpoint, config)
            arrival = first_arrival(trajectory)
            integrals = [progress_legibility(trajectory, until=arrival, rule=rule) for rule in PROGRESS_RULES]
            row = [metrics["legibility_to_goal_equal"], *integrals, metrics["path_length"]]
            groups[name, scenario.viewpoint.label].append(row)
            by_scene[name, scenario.viewpoint.label][scenario.seed] = row
    rules = "".join(f"{rule:>14}" for rule in PROGRESS_RULES)
    print(f"{'planner':<16}{'view':<6}{'n':>4}{'to goal, equal':>16}{rules}{'path m':>8}")
    kept_rows, within = [], defaultdict(list)
    for (name, view), rows in sorted(groups.items()):
        table = np.array(rows, float)
        kept = table[~np.isnan(table[:, 0])]
        kept_rows.append(kept)
        means = "".join(f"{value:>14.3f}" for value in kept[:, 1:-1].mean(axis=0))
        print(f"{name:<16}{view:<6}{len(kept):>4}{kept[:, 0].mean():>16.3f}{means}{kept[:, -1].mean():>8.3f}")
        if len(kept) > 2:  # across the scenes of one planner and view: what a policy's training can move
            for i, rule in enumerate(PROGRESS_RULES):
                within[rule].append(np.corrcoef(kept[:, 0], kept[:, 1 + i])[0, 1])
    every = np.concatenate(kept_rows)
    for i, rule in enumerate(PROGRESS_RULES):
        correlation = float(np.corrcoef(every[:, 0], every[:, 1 + i])[0, 1]) if len(every) > 2 else math.nan
        # A rule whose integral is the score's own weighting lands on legibility - 0.5 itself.
        offset = float(np.mean(np.abs(every[:, 0] - 0.5 - every[:, 1 + i])))
        print(f"rule {rule!r}: correlation with equal-timing legibility to goal over {len(every)} paths "
              f"{correlation:.3f}; within a planner and view (mean over {len(within[rule])}) "
              f"{np.nanmean(within[rule]):.3f}; mean |legibility - 0.5 - integral| {offset:.3f}")

    print_against_the_expert(by_scene, PROGRESS_RULES)


def print_against_the_expert(by_scene, rules) -> None:
    """Per planner and view, paired over the scenes both reach: the planner's equal-timing
    legibility to goal minus the expert's, each rule's integral minus the expert's, and how often
    the integral orders the two paths as legibility does."""
    header = "".join(f"{rule + ' diff':>15}{'agree':>7}" for rule in rules)
    print(f"\nagainst the expert, scene by scene\n{'planner':<16}{'view':<6}{'n':>4}{'legibility diff':>16}{header}")
    for (name, view), scenes in sorted(by_scene.items()):
        expert = by_scene.get(("expert", view), {})
        if name == "expert" or not expert:
            continue
        pairs = np.array([(scenes[seed], expert[seed]) for seed in scenes if seed in expert], float)
        if not len(pairs):
            continue
        pairs = pairs[~np.isnan(pairs[:, :, 0]).any(axis=1)]
        diff = pairs[:, 0, :] - pairs[:, 1, :]
        cells = "".join(f"{diff[:, 1 + i].mean():>+15.3f}{np.mean(np.sign(diff[:, 1 + i]) == np.sign(diff[:, 0])):>7.0%}"
                        for i in range(len(rules)))
        print(f"{name:<16}{view:<6}{len(diff):>4}{diff[:, 0].mean():>+16.3f}{cells}")


if __name__ == "__main__":
    main()
