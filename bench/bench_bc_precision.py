"""Where BC's misses come from: a perfect imitator through the same action path, BC on its
training scenes against held-out ones, and BC's action and resting point at the expert's goal.

    .venv/bin/python bench/bench_bc_precision.py [--model data/bc] [--episodes 20] [--view side --view top]

1. *Perfect imitator*: every training demonstration's BC targets (one every prediction period,
   80 ms) commanded open loop through BC's own action path (position servos, the target held for
   the period). If this misses, the env, the servos or the downsampling are at fault.
2. *BC on training scenes against held-out scenes* (seeds 10000+): a gap between them is a
   generalisation problem, not compounding error (which would show on both).
3. *At the goal* (held-out scenes, the expert's own plan for each, about 1 s each): the tool-tip
   step BC takes from the expert's final state (ideal: 0), and BC's resting point, iterating the
   policy from there until it stops moving (its distance to the goal is where BC settles).
4. *Misses*: where a failed episode was headed, BC's resting point from its final state: beyond
   2 cm it settles off the goal; within, it was on its way when the 4 s episode ended.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from planners.bc import DEFAULT_BC_DIR, BCModel, BCPlanner, demo_stride, tool_tips  # noqa: E402
from planners.demos import DEFAULT_DEMOS_DIR, DemoLibrary, Demonstration  # noqa: E402
from robot.rollout import rollout  # noqa: E402
from robot.scenario import Scenario  # noqa: E402
from robot.viewpoint import Viewpoint  # noqa: E402

TOLERANCE = 0.02
RESTING_ITERATIONS = 300


def perfect_imitator(planner: BCPlanner, demo: Demonstration) -> float:
    """Closest approach (m) when the demo's BC targets are commanded open loop."""
    stride, k = demo_stride(demo, planner.model.config), planner.steps_per_prediction
    targets = demo.joints[::stride]

    def act(_obs: np.ndarray, step: int) -> np.ndarray:
        return targets[min(step // k + 1, len(targets) - 1)]

    trajectory = rollout(planner.env, act, demo.scenario, "perfect-imitator")
    return float(np.min(np.linalg.norm(trajectory.tip_positions - np.asarray(demo.scenario.goal), axis=1)))


def closed_loop(planner: BCPlanner, scenario: Scenario) -> tuple[float, float, float]:
    """(closest approach, final distance, resting point's distance from the final state) of one
    BC episode, m."""
    trajectory = planner.plan(scenario)
    distance = np.linalg.norm(trajectory.tip_positions - np.asarray(scenario.goal), axis=1)
    return float(distance.min()), float(distance[-1]), resting_distance(planner.model, scenario, trajectory.joints[-1])


def resting_distance(model: BCModel, scenario: Scenario, joints: np.ndarray) -> float:
    """Distance (m) from the goal of where the policy comes to rest, iterated from ``joints``."""
    q = np.asarray(joints, float).copy()
    for _ in range(RESTING_ITERATIONS):
        q = model.next_joints(scenario, q)
    return float(np.linalg.norm(tool_tips(q)[0] - np.asarray(scenario.goal)))


def at_the_goal(model: BCModel, demo: Demonstration) -> tuple[float, float]:
    """(tool-tip step from the expert's final state, resting point's distance to the goal), m."""
    final = demo.joints[-1]
    step = float(np.linalg.norm(np.diff(tool_tips(np.stack([final, model.next_joints(demo.scenario, final)])), axis=0)))
    return step, resting_distance(model, demo.scenario, final)


def rates(values: list[float]) -> str:
    v = np.asarray(values)
    return (f"{np.mean(v <= TOLERANCE):4.0%} within 2 cm, {np.mean(v <= 0.1):4.0%} within 10 cm, "
            f"median {100 * np.median(v):.2f} cm")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=DEFAULT_BC_DIR)
    parser.add_argument("--demos", type=Path, action="append", help="training demonstration folders (default data/demos)")
    parser.add_argument("--episodes", type=int, default=20, help="held-out scenes per viewpoint")
    parser.add_argument("--view", action="append", help="viewpoints (default side and top)")
    args = parser.parse_args()
    from planners.expert import LegibleOptimizer

    model = BCModel.load(args.model)
    planner = BCPlanner(model=model, stop_on_success=False)
    views = args.view or ["side", "top"]
    demos = [d for folder in args.demos or [DEFAULT_DEMOS_DIR] for d in DemoLibrary.load(folder).all()]
    print(f"BC model {args.model} ({len(demos)} training demonstrations, config {model.config})")
    print(f"1. perfect imitator on the training demos: {rates([perfect_imitator(planner, d) for d in demos])}")
    train = [closed_loop(planner, d.scenario) for d in demos if d.scenario.viewpoint.label in views]
    print(f"2. BC on its training scenes ({', '.join(views)}; closest approach): {rates([t[0] for t in train])}")
    optimizer = LegibleOptimizer()
    for view in views:
        scenes = [Scenario.sample(10_000 + i, viewpoint=Viewpoint.parse(view)) for i in range(args.episodes)]
        held = [closed_loop(planner, s) for s in scenes]
        print(f"   BC on held-out {view} scenes: {rates([h[0] for h in held])}")
        goal = [at_the_goal(model, optimizer.demonstration(s, seed=s.seed)) for s in scenes]
        steps, resting = zip(*goal, strict=True)
        print(f"3. {view}: step from the expert's goal state median {100 * np.median(steps):.2f} cm (max "
              f"{100 * np.max(steps):.2f}); resting point {rates(list(resting))}")
        misses = [h for h in held if h[0] > TOLERANCE]
        off = [h for h in misses if h[2] > TOLERANCE]
        print(f"4. {view}: {len(misses)} misses; {len(off)} settle off the goal (resting point "
              f"{', '.join(f'{100 * h[2]:.1f}' for h in off)} cm), {len(misses) - len(off)} were on their way "
              f"(final distances {', '.join(f'{100 * h[1]:.1f}' for h in misses if h[2] <= TOLERANCE)} cm)")


if __name__ == "__main__":
    main()
