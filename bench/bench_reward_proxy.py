"""How well the progress legibility term's integral stands for legibility under equal timing.

The env's ``legibility_progress_weight`` term pays, over an episode, W times
``robot.legibility.progress_legibility`` of the path (docs/planners.md, "Legibility-aware rewards
for SAC"). This script plans held-out scenes (seeds 10000+, as ``legible evaluate``) with several
planners and prints, per planner and view, the mean equal-timing legibility to the goal, the mean
progress integral up to the first arrival, the mean path length, and the correlation of the two
figures over every path (docs/planners.md quotes 0.973 over 238 paths: six planners, 20 scenes,
two views, two paths that cannot be played in 2.4 s left out).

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
    from robot.trajectory import first_arrival

    config = EvaluationConfig(episodes=args.episodes)
    planners, skipped = load_planners(args.planner or DEFAULT_PLANNERS)
    for name, why in skipped.items():
        print(f"skipped {name}: {why}")
    groups: dict[tuple[str, str], list[tuple[float, float, float]]] = defaultdict(list)
    for scenario in evaluation_scenarios(config):
        for name, planner in planners.items():
            trajectory = planner.plan(scenario)
            metrics = episode_metrics(trajectory, scenario.viewpoint, config)
            integral = progress_legibility(trajectory, until=first_arrival(trajectory))
            groups[name, scenario.viewpoint.label].append(
                (metrics["legibility_to_goal_equal"], integral, metrics["path_length"]))
    print(f"{'planner':<16}{'view':<6}{'n':>4}{'to goal, equal':>16}{'progress integral':>19}{'path m':>8}")
    pairs = []
    for (name, view), rows in sorted(groups.items()):
        table = np.array(rows, float)
        kept = table[~np.isnan(table[:, 0])]
        pairs += kept[:, :2].tolist()
        print(f"{name:<16}{view:<6}{len(kept):>4}{kept[:, 0].mean():>16.3f}{kept[:, 1].mean():>19.3f}{kept[:, 2].mean():>8.3f}")
    both = np.array(pairs)
    correlation = float(np.corrcoef(both[:, 0], both[:, 1])[0, 1]) if len(both) > 2 else math.nan
    print(f"correlation of the progress integral with equal-timing legibility to goal over {len(both)} paths: "
          f"{correlation:.3f}")


if __name__ == "__main__":
    main()
