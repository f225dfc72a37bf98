"""Dragan legibility (robot.legibility) against values worked out by hand.

With the observer's rationality beta = 20 / m, two objects and a uniform prior,

    P(G | S -> Q) = 1 / (1 + exp(-beta * ((dG(S) - dG(Q)) - (dD(S) - dD(Q)))))

with dG, dD the distances to the goal and the distraction in the observer's view plane, and
the legibility of samples at times t_i is the trapezoidal ∫ P (T - t) dt / ∫ (T - t) dt.
"""

import math

import numpy as np
import pytest

from robot.legibility import LegibilityConfig, confidence_time, goal_probabilities, legibility_score
from robot.scenario import Scenario
from robot.trajectory import Trajectory
from robot.viewpoint import Viewpoint

TOP, SIDE = Viewpoint.preset("top"), Viewpoint.preset("side")
GOAL, DISTRACTION = (0.5, 0.1, 0.01), (0.5, -0.1, 0.01)


def trajectory_through(points, viewpoint: Viewpoint, times=None) -> Trajectory:
    points = np.asarray(points, float)
    n = len(points)
    times = np.arange(n, dtype=float) if times is None else np.asarray(times, float)
    return Trajectory(times, np.zeros((n, 6)), points, np.tile([1.0, 0, 0, 0], (n, 1)),
                      Scenario(GOAL, DISTRACTION, viewpoint), "hand", False)


def logistic(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x))


def test_straight_reach_between_two_equidistant_objects_says_nothing():
    """From above, a reach along y = 0 stays equally far from both objects: 0.5 throughout."""
    path = np.linspace([0.3, 0.0, 0.3], [0.5, 0.0, 0.01], 20)
    trajectory = trajectory_through(path, TOP)
    np.testing.assert_allclose(goal_probabilities(TOP.project(path), TOP.project(np.array([GOAL, DISTRACTION]))),
                               0.5, atol=1e-12)
    assert legibility_score(trajectory) == pytest.approx(0.5, abs=1e-12)
    assert confidence_time(trajectory) == (None, None)


def test_hand_computed_belief_and_legibility():
    """S = (0.5, 0, 0.3) seen from above is 0.1 m from both objects; Q = (0.5, 0.05, .) is
    0.05 m from the goal and 0.15 m from the distraction: P = logistic(20 * (0.05 + 0.05)) =
    logistic(2) = 0.8808. At the goal, P = logistic(20 * (0.1 + 0.1)) = logistic(4) = 0.9820.
    Samples at t = 0, 1, 2 with P = (0.5, 0.8808, 0.9820): f = (2, 1, 0), ∫ f = 2, ∫ P f =
    P0 + P1, so legibility = (0.5 + 0.8808) / 2 = 0.6904 (the last sample has weight 0)."""
    trajectory = trajectory_through([(0.5, 0.0, 0.3), (0.5, 0.05, 0.2), GOAL], TOP)
    probs = goal_probabilities(TOP.project(trajectory.tip_positions),
                               TOP.project(np.array([GOAL, DISTRACTION])), rationality=20.0)
    np.testing.assert_allclose(probs[:, 0], [0.5, logistic(2.0), logistic(4.0)], atol=1e-12)
    np.testing.assert_allclose(probs.sum(axis=1), 1.0)
    assert logistic(2.0) == pytest.approx(0.8808, abs=1e-4)
    assert legibility_score(trajectory) == pytest.approx((0.5 + logistic(2.0)) / 2, abs=1e-12)
    # until=1: T = 1, f = (1, 0): the legibility of the prefix is the start belief only.
    assert legibility_score(trajectory, until=1) == pytest.approx(0.5, abs=1e-12)
    # The model observer is sure (0.8) of the goal at the second sample, t = 1.
    assert confidence_time(trajectory) == (1.0, 0)
    # A less rational observer (beta = 10) infers less: logistic(1) at Q.
    low = legibility_score(trajectory, config=LegibilityConfig(rationality=10.0))
    assert low == pytest.approx((0.5 + logistic(1.0)) / 2, abs=1e-12)


def test_reach_away_from_the_distraction_approaches_certainty():
    """Moving from S straight away from the distraction (towards and past the goal, +y), the
    belief grows as logistic(20 * 2 * progress) while the path lies between the objects."""
    steps = np.linspace(0.0, 0.3, 31)
    path = np.column_stack([np.full_like(steps, 0.5), steps, np.full_like(steps, 0.2)])
    trajectory = trajectory_through(path, TOP)
    probs = goal_probabilities(TOP.project(path), TOP.project(np.array([GOAL, DISTRACTION])))[:, 0]
    between = steps <= 0.1
    np.testing.assert_allclose(probs[between], [logistic(40 * y) for y in steps[between]], atol=1e-12)
    assert np.all(np.diff(probs) >= 0) and probs[-1] == pytest.approx(logistic(4.0), abs=1e-9)
    # Past the goal both distances grow alike: the belief stays at logistic(4) = 0.982.
    hand = np.array([logistic(40 * min(y, 0.1)) for y in steps])
    times = trajectory.times
    weight = times[-1] - times
    expected = np.trapezoid(hand * weight) / np.trapezoid(weight)
    assert legibility_score(trajectory) == pytest.approx(expected, abs=1e-12)
    assert probs[-1] > 0.98


def test_the_projection_drops_what_the_viewpoint_cannot_see():
    """The same sideways reach (+y, towards the goal) is read from above but is invisible from
    the side, which sees only x and z (both objects have the same x and z); a pure rise is
    invisible from above."""
    sideways = [(0.5, 0.0, 0.3), (0.5, 0.05, 0.3), (0.5, 0.1, 0.3)]
    assert legibility_score(trajectory_through(sideways, TOP)) == pytest.approx((0.5 + logistic(2.0)) / 2)
    assert legibility_score(trajectory_through(sideways, SIDE)) == pytest.approx(0.5, abs=1e-12)
    rise = [(0.5, 0.05, 0.1), (0.5, 0.05, 0.2), (0.5, 0.05, 0.3)]
    assert legibility_score(trajectory_through(rise, TOP)) == pytest.approx(0.5, abs=1e-12)
    # A viewpoint argument overrides the trajectory's own.
    assert legibility_score(trajectory_through(sideways, SIDE), viewpoint=TOP) == pytest.approx(
        (0.5 + logistic(2.0)) / 2)


def test_time_weighting_favours_early_certainty():
    """Same path, reaching the informative point early or late: f(t) = T - t weights early."""
    points = [(0.5, 0.0, 0.3), (0.5, 0.05, 0.3), (0.5, 0.05, 0.3), (0.5, 0.05, 0.3)]
    early = trajectory_through(points, TOP, times=[0, 1, 2, 3])
    late = trajectory_through([points[0], points[0], points[0], points[1]], TOP, times=[0, 1, 2, 3])
    p = logistic(2.0)
    # early: P = (0.5, p, p, p), f = (3, 2, 1, 0), ∫ f = 4.5, ∫ P f by trapezoids
    f = np.array([3.0, 2.0, 1.0, 0.0])
    values = np.array([0.5, p, p, p]) * f
    expected = np.sum((values[1:] + values[:-1]) / 2) / 4.5
    assert legibility_score(early) == pytest.approx(expected, abs=1e-12)
    assert legibility_score(late) == pytest.approx(0.5, abs=1e-12)  # certainty at the last sample only


def test_progress_legibility_is_what_the_env_pays_and_ranks_paths_as_equal_timing_does():
    """The env's progress legibility term, summed over an episode, is ``progress_legibility``
    times its weight; and over held-out paths of several planners that integral ranks paths
    as their legibility to the goal under equal timing does (the reason the term pays it)."""
    from planners.base import make_planner
    from planners.evaluate import EvaluationConfig, episode_metrics
    from robot.env import LegibleReachEnv
    from robot.legibility import progress_legibility
    from robot.reward import RewardConfig
    from robot.rollout import rollout
    from robot.trajectory import first_arrival

    weight = 7.0
    env = LegibleReachEnv(control_mode="position", reward=RewardConfig(legibility_progress_weight=weight))
    expert = make_planner("expert", limits=None)
    scenario = Scenario.sample(10_003, viewpoint=Viewpoint.preset("top"))
    demo = expert.plan(scenario)
    paid: list[float] = []
    replayed = rollout(env, lambda _obs, step: demo.joints[min(step + 1, len(demo) - 1)], scenario, "replay",
                       on_step=lambda info: paid.append(info["reward_legibility_progress"]))
    assert sum(paid) == pytest.approx(weight * progress_legibility(replayed), rel=1e-9, abs=1e-12)
    assert 0.1 < progress_legibility(replayed) < 0.5

    config = EvaluationConfig()
    integral, equal = [], []
    for name in ("straight", "expert", "sac"):
        planner = make_planner(name)
        for seed in range(10_000, 10_004):
            for view in ("side", "top"):
                trajectory = planner.plan(Scenario.sample(seed, viewpoint=Viewpoint.preset(view)))
                metrics = episode_metrics(trajectory, trajectory.scenario.viewpoint, config)
                integral.append(progress_legibility(trajectory, until=first_arrival(trajectory)))
                equal.append(metrics["legibility_to_goal_equal"])
    assert np.corrcoef(integral, equal)[0, 1] > 0.9


def test_the_score_rule_pays_a_path_the_same_at_any_speed_and_the_end_rule_pays_for_speed():
    """One curved path, sampled at 100 points and at every 11th of them (the same path, ends
    included, crossed eleven times faster): the trapezoidal rules' integrals barely move, while the
    first rule ("end", the belief at each step's end) pays the faster crossing visibly more. The
    score rule's integral is close to the path's legibility to the goal minus 0.5 when the path is
    timed as equal timing times it (minimum-jerk progress along its length)."""
    from robot.kinematics import minimum_jerk
    from robot.legibility import progress_legibility

    start, goal = np.array([0.3, 0.0, 0.3]), np.array(GOAL)
    s = np.linspace(0.0, 1.0, 100)[:, None]
    away = np.array([0.0, 0.12, 0.0]) * np.sin(np.pi * s)  # bows away from the distraction
    path = start + s * (goal - start) + away
    dense, sparse = trajectory_through(path, TOP), trajectory_through(path[::11], TOP)
    change = {rule: progress_legibility(sparse, rule=rule) - progress_legibility(dense, rule=rule)
              for rule in ("score", "trapezoid", "end")}
    assert change["end"] > 0.02, change
    assert abs(change["score"]) < 0.005 and abs(change["trapezoid"]) < 0.005, change

    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    times = np.linspace(0.0, 1.0, 400)
    along = np.column_stack([np.interp(minimum_jerk(times) * arc[-1], arc, path[:, k]) for k in range(3)])
    equal = legibility_score(trajectory_through(along, TOP, times))
    assert progress_legibility(dense, rule="score") == pytest.approx(equal - 0.5, abs=0.02)
    assert progress_legibility(dense, rule="trapezoid") > equal - 0.5 + 0.05  # uniform weighting is not the score's
