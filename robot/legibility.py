"""Dragan-style goal inference and legibility (Dragan, Lee & Srinivasa, HRI 2013), computed in
the observer's projected view plane (Nikolaidis et al., HRI 2016).

An observer who has seen the path from S to Q believes in goal G with

    P(G | S -> Q)  ∝  exp(beta * (V_G(S) - V_G(Q))) * P(G)

where V_G is the optimal cost-to-go (here: straight-line distance in the view plane, so the
cost of the path so far cancels between goals) and beta the observer's rationality (1/m).
The legibility of a trajectory is the time-weighted mean belief in the true goal,

    Legibility = ∫ P(G* | S -> xi(t)) f(t) dt / ∫ f(t) dt,   f(t) = T - t,

so early certainty counts most.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot.reward import approach_travel, progress_payment, remaining_progress
from robot.trajectory import Trajectory
from robot.viewpoint import Viewpoint


@dataclass(frozen=True)
class LegibilityConfig:
    rationality: float = 20.0  # beta, 1/m: 5 cm of progress towards one goal = e^1 odds
    confidence_threshold: float = 0.8  # belief at which the model observer names the goal


def goal_probabilities(path: np.ndarray, goals: np.ndarray, rationality: float = LegibilityConfig.rationality,
                       prior: np.ndarray | None = None) -> np.ndarray:
    """Belief in each goal after each prefix of ``path``.

    path: (T, D) points in the view plane (or 3D); goals: (K, D). Returns (T, K), rows sum to 1."""
    path, goals = np.asarray(path, float), np.asarray(goals, float)
    cost_to_go = np.linalg.norm(path[:, None, :] - goals[None, :, :], axis=-1)  # (T, K)
    logits = rationality * (cost_to_go[0][None, :] - cost_to_go)
    if prior is not None:
        logits = logits + np.log(np.asarray(prior, float))[None, :]
    logits -= logits.max(axis=1, keepdims=True)
    weights = np.exp(logits)
    return weights / weights.sum(axis=1, keepdims=True)


def projected_goal_probabilities(trajectory: Trajectory, viewpoint: Viewpoint | None = None,
                                 config: LegibilityConfig = LegibilityConfig()) -> np.ndarray:
    """(T, 2) belief in (goal, distraction) along the trajectory, seen from ``viewpoint``
    (the trajectory's own scenario viewpoint by default)."""
    viewpoint = viewpoint or trajectory.scenario.viewpoint
    path = viewpoint.project(trajectory.tip_positions)
    goals = viewpoint.project(np.array([trajectory.scenario.goal, trajectory.scenario.distraction]))
    return goal_probabilities(path, goals, config.rationality)


def time_weighted_mean(values: np.ndarray, times: np.ndarray) -> float:
    """∫ v(t) (T - t) dt / ∫ (T - t) dt by the trapezoidal rule."""
    times = np.asarray(times, float) - times[0]
    weight = times[-1] - times
    return float(np.trapezoid(values * weight, times) / np.trapezoid(weight, times))


def legibility_score(trajectory: Trajectory, viewpoint: Viewpoint | None = None,
                     config: LegibilityConfig = LegibilityConfig(), until: int | None = None) -> float:
    """Viewpoint-projected Dragan legibility of ``trajectory`` in [0, 1] (0.5 = no information);
    with ``until``, of its prefix up to sample ``until`` (T = that sample's time)."""
    probs = projected_goal_probabilities(trajectory, viewpoint, config)
    end = None if until is None else until + 1
    return time_weighted_mean(probs[:end, 0], trajectory.times[:end])


def progress_legibility(trajectory: Trajectory, viewpoint: Viewpoint | None = None,
                        config: LegibilityConfig = LegibilityConfig(), until: int | None = None,
                        rule: str = "score") -> float:
    """The integral of (P(G* | S -> Q) - 0.5) over the progress towards the goal, each stretch of
    progress counted once (rho = d_goal / d_goal(start), or along the path for the arc rules:
    ``robot.reward.remaining_progress``; progress = the drop of rho below its smallest value so
    far, weighted by ``rule``'s measure, ``robot.reward.progress_payment``):
    what the env's progress legibility term pays over the trajectory, per unit of its weight.
    It depends on the path alone, not on its timing; with ``until``, up to sample ``until``."""
    probs = projected_goal_probabilities(trajectory, viewpoint, config)[:, 0]
    end = None if until is None else until + 1
    tips = trajectory.tip_positions[:end]
    distance = np.linalg.norm(tips - np.asarray(trajectory.scenario.goal), axis=1)
    steps = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    travelled = approach_travel(distance, steps) if rule == "arc-approach" else np.concatenate([[0.0], np.cumsum(steps)])
    best = np.minimum.accumulate(remaining_progress(rule, distance, float(distance[0]), travelled))
    paid, made = progress_payment(rule, probs[:len(best) - 1], probs[1:len(best)], best[:-1], best[1:])
    return float(np.sum((paid - 0.5) * made))


def confidence_time(trajectory: Trajectory, viewpoint: Viewpoint | None = None,
                    config: LegibilityConfig = LegibilityConfig()) -> tuple[float | None, int | None]:
    """When the model observer first believes in one object above the threshold, and which
    (0 = goal, 1 = distraction); (None, None) if it never does."""
    probs = projected_goal_probabilities(trajectory, viewpoint, config)
    hits = np.argwhere(probs >= config.confidence_threshold)
    if len(hits) == 0:
        return None, None
    step, choice = hits[0]
    return float(trajectory.times[step] - trajectory.times[0]), int(choice)
