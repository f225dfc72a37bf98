"""When, along the motion, a planner's observer is less sure of the goal than the expert's.

Plans held-out scenes (seeds 10000+, as ``legible evaluate``) with the expert and one other
planner, plays each path on equal timing's common time law (``robot.timing.equal_timing``,
arrival at 2.4 s) and samples the model observer's belief in the true goal (projected Dragan
posterior, ``robot.legibility``) at fixed fractions of the time to arrival. Prints, per view, both
mean belief profiles, their difference, and that difference weighted as legibility to goal
weights it (T - t, normalised: the row sums to the planner's score minus the expert's, up to the
sampling grid). Scenes where either path cannot be played by 2.4 s or never arrives are left out
of both.

    .venv/bin/python bench/bench_belief_profile.py [--episodes 40] [-p sac-arc-w300-demos]
        [--policy data/<run>/seedN/policy.zip] [--view side --view top]
"""

from __future__ import annotations

import argparse

import numpy as np

from planners.base import make_planner
from planners.evaluate import EvaluationConfig
from robot.legibility import projected_goal_probabilities
from robot.scenario import Scenario
from robot.timing import TimingError, equal_timing
from robot.trajectory import Trajectory, first_arrival
from robot.viewpoint import Viewpoint

GRID = np.linspace(0.0, 1.0, 11)  # fractions of the time to arrival


def belief_profile(trajectory: Trajectory, config: EvaluationConfig) -> tuple[np.ndarray, float] | None:
    """(belief in the goal on ``GRID``, legibility to goal) under equal timing; None where the path
    cannot be played by the common arrival time or never arrives."""
    try:
        timed = equal_timing(trajectory, config.equal_arrival_time, config.equal_duration,
                             tolerance=config.success_tolerance)
    except TimingError:
        return None
    arrival = first_arrival(timed, config.success_tolerance)
    if arrival is None or arrival < 1:
        return None
    belief = projected_goal_probabilities(timed)[: arrival + 1, 0]
    fraction = (timed.times[: arrival + 1] - timed.times[0]) / (timed.times[arrival] - timed.times[0])
    weight = 1.0 - fraction
    return np.interp(GRID, fraction, belief), float(np.trapezoid(belief * weight, fraction) / np.trapezoid(weight, fraction))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=40, help="held-out scenes per view")
    parser.add_argument("-p", "--planner", default="sac-arc-w300-demos", help="the planner set against the expert")
    parser.add_argument("--policy", default=None, help="policy file for a SAC planner (default: the shipped one)")
    parser.add_argument("--view", action="append", default=None, help="side, top or AZ,EL[,DIST] (default side and top)")
    args = parser.parse_args()
    config = EvaluationConfig()
    expert = make_planner("expert")
    other = make_planner(args.planner, **({"policy_path": args.policy} if args.policy else {}))
    weight = 1.0 - GRID
    weight = weight / np.trapezoid(weight, GRID)
    for view in args.view or ["side", "top"]:
        profiles: dict[str, list[np.ndarray]] = {"expert": [], args.planner: []}
        scores: dict[str, list[float]] = {"expert": [], args.planner: []}
        for i in range(args.episodes):
            scenario = Scenario.sample(config.seed_base + i, viewpoint=Viewpoint.parse(view))
            theirs_one, ours_one = (belief_profile(planner.plan(scenario), config) for planner in (expert, other))
            if theirs_one is None or ours_one is None:
                continue
            for name, (profile, score) in (("expert", theirs_one), (args.planner, ours_one)):
                profiles[name].append(profile)
                scores[name].append(score)
        ours, theirs = np.mean(profiles[args.planner], axis=0), np.mean(profiles["expert"], axis=0)
        print(f"{view}: {len(scores['expert'])} scenes; legibility to goal, equal timing: expert "
              f"{np.mean(scores['expert']):.4f}, {args.planner} {np.mean(scores[args.planner]):.4f}")
        rows = (("time to arrival", GRID, "{:6.1f}"), ("expert", theirs, "{:6.3f}"), (args.planner, ours, "{:6.3f}"),
                ("difference", ours - theirs, "{:+6.3f}"), ("weighted as the score", (ours - theirs) * weight, "{:+6.3f}"))
        for label, values, form in rows:
            print(f"  {label[:24]:>24} " + " ".join(form.format(v) for v in values))


if __name__ == "__main__":
    main()
