"""When, under equal timing, each planner makes its progress towards the goal and what the
observer believes by then: the check behind docs/planners.md's note on the progress term's
``score`` rule, which times progress by the goal distance where equal timing times the arc length.

For held-out scenes (seeds 10000+, as ``legible evaluate``) each planner's path is put on equal
timing (``robot.timing.equal_timing``, the evaluation's 2.4 s arrival) and sampled at fractions
of the time to its first arrival: the progress made (1 - the smallest d_goal / d_goal(start) so
far) and the observer's projected belief in the goal; then the belief at fractions of progress.

    .venv/bin/python bench/bench_progress_timing.py [--episodes 20] [-p expert -p sac-score ...]
"""

from __future__ import annotations

import argparse
import os
import sys
from collections import defaultdict
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

FRACTIONS = np.array([0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=20, help="held-out scenes per view")
    parser.add_argument("-p", "--planner", action="append", help="planners (default expert, sac-score)")
    args = parser.parse_args()

    from planners.evaluate import EvaluationConfig, evaluation_scenarios, load_planners
    from robot.legibility import projected_goal_probabilities
    from robot.timing import TimingError, equal_timing
    from robot.trajectory import first_arrival

    config = EvaluationConfig(episodes=args.episodes)
    planners, skipped = load_planners(args.planner or ("expert", "sac-score"))
    for name, why in skipped.items():
        print(f"skipped {name}: {why}")
    by_time: dict[tuple[str, str], list] = defaultdict(list)
    by_progress: dict[tuple[str, str], list] = defaultdict(list)
    for scenario in evaluation_scenarios(config):
        for name, planner in planners.items():
            try:
                timed = equal_timing(planner.plan(scenario), config.equal_arrival_time, config.equal_duration)
            except TimingError:
                continue
            arrival = first_arrival(timed, config.success_tolerance)
            if arrival is None or arrival < 2:
                continue
            t = timed.times[: arrival + 1] - timed.times[0]
            belief = projected_goal_probabilities(timed, scenario.viewpoint)[: arrival + 1, 0]
            distance = np.linalg.norm(timed.tip_positions[: arrival + 1] - np.asarray(scenario.goal), axis=1)
            progress = 1 - np.minimum.accumulate(distance / distance[0])
            at = FRACTIONS * t[-1]
            key = (scenario.viewpoint.label, name)
            by_time[key].append((np.interp(at, t, progress), np.interp(at, t, belief)))
            by_progress[key].append(np.interp(FRACTIONS, progress, belief))
    header = "".join(f"{f:>7.0%}" for f in FRACTIONS)
    for (view, name), rows in sorted(by_time.items()):
        table = np.array(rows)
        print(f"{view:<6}{name:<14}n={len(table):<4} at a fraction of the time:{header}")
        print(f"{'':<26}progress made            {''.join(f'{v:>7.3f}' for v in table[:, 0].mean(axis=0))}")
        print(f"{'':<26}belief in the goal       {''.join(f'{v:>7.3f}' for v in table[:, 1].mean(axis=0))}")
        beliefs = np.array(by_progress[view, name]).mean(axis=0)
        print(f"{'':<26}belief at that progress  {''.join(f'{v:>7.3f}' for v in beliefs)}")


if __name__ == "__main__":
    main()
