"""DAgger for the behaviour-cloning policy (Ross, Gordon & Bagnell, AISTATS 2011), beyond the
paper (``BCConfig.dagger_rounds``; 0 = the paper's plain behaviour cloning).

Plain BC learns only the states the demonstrations pass through; in closed loop the policy's own
small errors take it to states it never saw, and near the goal that leaves it resting a few
centimetres off (docs/planners.md). DAgger trains on the states the policy itself visits:

1. fit BC on the demonstrations (``planners.bc.train_bc``);
2. roll the policy out closed loop (``BCPlanner``, the whole episode, position servos) on the
   scene of every training demonstration, and keep each state where it made a prediction;
3. have the expert label each such state (``expert_labels``): the label is where the expert's
   demonstration of that scene goes next from its recorded state nearest (joint space) to the
   visited one, one prediction period (80 ms) further on. From a
   state on the demonstration this is exactly the BC target; from one off it, it steers back
   onto the expert's path (and at the goal, onto the goal);
4. add the labelled pairs to the data set, fit a fresh network on all of it, and go to 2.

The labeller needs no new optimisation: every training scene already has the expert's plan (its
demonstration), so a round costs rollouts and a fit, not expert calls.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from planners.bc import BCModel, BCPlanner, demo_stride, features, fit_bc
from planners.demos import Demonstration


def expert_labels(demo: Demonstration, visited: np.ndarray, stride: int) -> np.ndarray:
    """(n, 6) next joint states for visited joint states (n, 6): the demonstration's state one
    prediction period after its recorded state nearest each visited one."""
    recorded = demo.joints
    distances = np.linalg.norm(visited[:, None, :] - recorded[None, :, :], axis=2)
    nearest = np.argmin(distances, axis=1)
    return recorded[np.minimum(nearest + stride, len(recorded) - 1)]


def visited_states(planner: BCPlanner, demo: Demonstration) -> tuple[np.ndarray, bool]:
    """The joint states at which the policy predicted, over a whole episode of the demo's scene,
    and whether it reached the goal."""
    trajectory = planner.plan(demo.scenario)
    return trajectory.joints[:-1:planner.steps_per_prediction], trajectory.success


def dagger(model: BCModel, demos: Sequence[Demonstration], x: np.ndarray, y: np.ndarray,
           rng: np.random.Generator, progress: bool = True) -> BCModel:
    """``model.config.dagger_rounds`` rounds of DAgger from the BC fit ``model`` on pairs (x, y)."""
    config = model.config
    history: list[dict[str, Any]] = []
    base_summary = dict(model.summary)
    for round_index in range(1, config.dagger_rounds + 1):
        planner = BCPlanner(model=model, stop_on_success=False)
        xs, ys, reached = [x], [y], 0
        for demo in demos:
            states, success = visited_states(planner, demo)
            reached += success
            xs.append(features(demo.scenario, states, config))
            ys.append(expert_labels(demo, states, demo_stride(demo, config)))
        x, y = np.vstack(xs), np.vstack(ys)
        history.append({"round": round_index, "training_scene_success_before": reached / len(demos),
                        "pairs": int(len(x))})
        model = fit_bc(x, y, replace(config, seed=config.seed + round_index), progress,
                       f"DAgger round {round_index}/{config.dagger_rounds}")
        model.config = config
    planner = BCPlanner(model=model, stop_on_success=False)
    final = float(np.mean([visited_states(planner, demo)[1] for demo in demos]))
    model.summary = {**model.summary, "demos": len(demos), "bc_fit": {k: v for k, v in base_summary.items()
                                                                      if k != "loss_curve_every_10"},
                     "dagger": history, "training_scene_success": final}
    return model
