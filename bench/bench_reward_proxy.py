"""How well the progress legibility term's integral stands for legibility under equal timing.

The env's ``legibility_progress_weight`` term pays, over an episode, W times
``robot.legibility.progress_legibility`` of the path (docs/planners.md, "Legibility-aware rewards
for SAC"). This script plans held-out scenes (seeds 10000+, as ``legible evaluate``) with several
planners and prints, per planner and view, the mean equal-timing legibility to the goal, the mean
progress integral up to the first arrival under each of the term's rules
(``robot.reward.PROGRESS_RULES``), the mean path length, and for each rule the correlation of the
two figures over every path and within each planner and view, and how far the integral lies from
legibility - 0.5 (docs/planners.md quotes the figures).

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
    for scenario in evaluation_scenarios(config):
        for name, planner in planners.items():
            trajectory = planner.plan(scenario)
            metrics = episode_metrics(trajectory, scenario.viewpoint, config)
            arrival = first_arrival(trajectory)
            integrals = [progress_legibility(trajectory, until=arrival, rule=rule) for rule in PROGRESS_RULES]
            groups[name, scenario.viewpoint.label].append(
                [metrics["legibility_to_goal_equal"], *integrals, metrics["path_length"]])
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


if __name__ == "__main__":
    main()
