"""The viewpoint-aware legibility reward of the paper (Eq. 1):

    r = -a1 * d_goal + a2 * g(d_distract, b1) - a3 * e_rot + a4 * g(z, b2),
    g(x, y) = -1 if x <= y else 0

d_goal: 3D distance tool tip -> goal; d_distract: tool tip -> distraction measured in the
viewpoint's projected plane; e_rot: rotation angle between the tool's and the goal orientation;
z: tool-tip height above the table.

Beyond the paper, an optional legibility term (``legibility_weight``, 0 by default):

    r_leg = w * (P(G* | S -> Q) - 0.5)

with P the observer's Dragan posterior on the true goal after seeing the tool tip move from
its start S to Q, in the viewpoint's projected plane (``robot.legibility``). Summed over an
episode it weights early certainty the way the legibility score's f(t) = T - t does: a step
of certainty earlier is one more step of reward. It also pays for speed: every step at the goal
earns w * (P_final - 0.5), so arriving a step earlier is worth as much as the belief gained on the
way, and the policy trades legible detours for early arrival.

A second option, paid per unit of progress instead of per step (``legibility_progress_weight``,
0 by default):

    r_prog = W * (P_paid - 0.5) * (M(1 - rho_best') - M(1 - rho_best)),   rho = d_goal / d_goal(S)

with rho_best the smallest rho before this step and rho_best' = min(rho_best, rho) after it. Each
stretch of progress towards the goal is paid once (a path that moves back and forth earns nothing
for coming back) and time spent at the goal earns nothing, so the term's sum over an episode is a
function of the path's geometry and not of its speed: W times the integral of (P - 0.5) dM over
the progress. ``legibility_progress_rule`` says how (``PROGRESS_RULES``):

* ``"score"`` (the default): the belief, taken as linear in the progress over each step, is
  integrated against M (``progress_payment``), and M is the share of the legibility score's weight f(t) = T - t that equal
  timing (``robot.timing.equal_timing``: minimum-jerk progress along the path) puts on the first
  sigma of the path: M(sigma) = 2 tau - tau^2 with sigma = 10 tau^3 - 15 tau^4 + 6 tau^5. The first
  tenth of the progress carries 43% of the weight, the first half 75%, as in the score, where the
  slow start of the time law and the falling f(t) make the early direction count most.
* ``"trapezoid"``: M(sigma) = sigma (progress weighted uniformly), which makes P_paid the mean of
  the beliefs at the step's two ends.
* ``"end"``: the belief at the step's end, M(sigma) = sigma: session 6's rule, kept for the runs
  trained with it (a config.json with the term on and no rule means it: ``EnvConfig.__post_init__``).
  A long (fast) step is paid at the higher belief it ends with, so it still pays a little for
  speed (about 1.5 of return at W = 100 on held-out paths).

* ``"arc"``: as ``"score"``, but the progress is measured along the path, as equal timing times
  it (minimum jerk on the arc length), not by the goal distance: sigma = s / (s + d_goal), s the
  path the tool tip has travelled, d_goal the straight rest (``remaining_progress``); rho_best
  above is the smallest 1 - sigma so far. A path whose first stretch goes across rather than
  towards the goal gains belief per unit of goal distance cheaply but late in time; ``"score"``
  pays it for that and ``"arc"`` does not (docs/planners.md).
* ``"arc-approach"``: as ``"arc"``, but s counts only the travel of steps that bring the tool tip
  closer to the goal than it has been (``approach_travel``). Under ``"arc"`` any motion lengthens
  s, so a tool tip that jitters a few centimetres from the goal, or loops and comes back, lowers
  d_goal / (s + d_goal) on its return and is paid again for ground it had covered (measured on
  ``sac-undiscounted``: up to 6 of return after step 20 for hovering 2-4 cm off the goal, paid 3.6
  times over by the discount compensation; docs/planners.md). A path that approaches all the way
  (the expert's, a legible arc) is measured as under ``"arc"``.

A third option changes Eq. 1's goal term so that it no longer charges a path by the second
(``goal_distance_cap``, None by default: Eq. 1 as published). Eq. 1 charges a1 * d_goal every
step, so under the arm's speed limits a path that swings out to be legible costs a1 * d_goal for
every extra step it takes (docs/planners.md measured about four times what the progress term pays
for the expert's geometry). With a cap c the goal term becomes

    r_goal = -a1 * min(d_goal', c)                                         (every step)
    r_goal_shaping = k * a1 * (max(d_goal - c, 0) - gamma * max(d_goal' - c, 0))   (potential-based)

(d_goal before the step, d_goal' after it). Within c of the goal it is Eq. 1's term and the shaping
is 0; farther away a step costs a1 * c whatever the distance, and the shaping, from the potential
Phi = -k * a1 * max(d_goal - c, 0) (Ng et al., 1999), pays k * a1 per metre of approach while its
discounted sum over an episode, k * a1 * (max(d_0 - c, 0) - gamma^T max(d_T - c, 0)), depends on
where the path starts and ends and not on how long it takes. ``shaping_discount`` must be the
learner's gamma (``SACConfig`` checks it) for that sum to telescope. ``goal_shaping_weight`` (k,
1 by default) scales it: any k leaves the sum a function of the start and the end, so which path
is best does not change. Measured (docs/planners.md), no k tried (1, 10, 30) learned to reach:
SAC bootstraps through the time limit and sees no clock, so a potential-based shaping shifts
every state's value by Phi and changes no action's worth against another; what pulls the tool in
is then a1 * c a step, against Eq. 1's a1 * d_goal. The option is kept for that record, not as a
remedy.

The progress term's sum over an episode is a function of the path, but the learner discounts it:
step k's payment counts gamma^k in the return from the start, so under Table I's gamma 0.95 the
progress a fast policy makes in its first few steps is worth almost twice what it makes ten steps
later, where the legibility score weighs the path by its equal-timing time law and not by the
seconds the policy took (``bench/bench_belief_profile.py`` measured ``sac-arc-w300-demos`` ahead
of the expert's belief early and behind it over the middle of the path). With
``progress_discount_compensation`` (off by default) the term pays step k at

    r_prog_k * gamma^-k,     gamma = ``shaping_discount`` (the learner's, as ``SACConfig`` checks)

so that its discounted sum from the start is the undiscounted one, W times the path's progress
integral, whatever the policy's speed (``info["progress_compensation"]`` is the factor). The
observation has no clock; the factor is a function of the step, not of the state. Uncapped, the
factor reaches 0.95^-60 = 22 by the expert's arrival and 169 at the episode's end, so progress an
exploring policy makes late is paid tens of times over (measured: the run learned to reach far
more slowly, 10% within 2 cm at 30K against 50-60%); ``progress_compensation_steps`` = N
compensates the first N steps only (gamma^-min(k, N)): over a fast policy's whole motion (it
arrives in about 17 steps) the term is undiscounted, and beyond it discounted as before, by at
most gamma^-N more.

A fourth option charges the path itself (``path_length_weight``, 0 by default: off):

    r_path = -w_path * |tip' - tip|                                        (every step)

the distance the tool tip moved in the step. Its sum over an episode is w_path times the path's
length, whatever its speed: with the cap above it stands in for the cost Eq. 1's goal term put on
a wander. The ``"arc"`` rule's progress s / (s + d_goal) grows with the path travelled s, so
without Eq. 1's cost per step a long wander where the observer leans towards the goal is paid as
progress (docs/planners.md measured a 2-3 m wander collecting 90% of the expert's progress term).

A fifth option pays for holding the tool tip on the goal (``goal_precision_weight``, 0 by
default: off):

    r_precision = w_prec * max(0, 1 - d_goal' / r_prec)                    (every step)

a bounded bonus, w_prec on the goal and falling linearly to 0 at ``goal_precision_radius`` (3 cm
by default), as dm_control's reaching tasks pay a tolerance around their target. Eq. 1's goal term
pulls with a1 = 6 per metre, 0.06 a step per centimetre, which under torque control at 25 Hz is
too weak a slope to settle the tip within 2 cm rather than hover 2-4 cm off it (measured on
``sac-undiscounted``: 90-100% of episodes come within 2 cm, only 65-80% end there;
docs/planners.md); the bonus's slope inside r_prec is w_prec / r_prec (67 per metre at w_prec = 2).
It reads only the goal distance, so it does not change how the path is paid before the last few
centimetres, though, paid per step (``goal_precision_rule`` ``"hold"``, the default), it adds to
Eq. 1's reward for arriving early: every step sooner on the goal earns w_prec more (measured:
the paths 0.003-0.005 less legible on average than without it; docs/planners.md). The rule ``"closest"`` pays it once instead,
for each new closest approach, as the progress term pays progress:

    r_precision = w_prec * (B(min(d_best, d_goal')) - B(d_best)),   B(d) = max(0, 1 - d / r_prec)

with d_best the smallest goal distance before the step, so that its sum over an episode is
w_prec * B(closest approach): a function of how close the path comes, not of when or for how long.
The rule ``"final"`` pays ``"hold"``'s bonus only over the episode's last
``goal_precision_final_steps`` steps (25: its last second), so that it pays for where the tool tip
settles and not for arriving early: an arrival a second sooner earns nothing more. A policy can
only learn when that is if it sees the time, so the rule needs ``LegibleReach-v2``, whose
observation holds the episode's elapsed share (``robot.env``).

``bench/bench_reward_proxy.py`` measures how well each rule's integral stands for legibility to
the goal under equal timing (docs/planners.md). Progress made where the observer leans towards
the distraction (P < 0.5) costs reward. Every term is returned by name so the env can put it in ``info`` (as Gymnasium's
MuJoCo envs and MuJoCo Playground do).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PROGRESS_RULES = ("score", "trapezoid", "end", "arc", "arc-approach")
# How the precision bonus pays: every step by the goal distance, once per new closest approach, or
# every step of the episode's last goal_precision_final_steps only.
PRECISION_RULES = ("hold", "closest", "final")
# The rules that measure progress along the path travelled, s / (s + d_goal).
ARC_RULES = ("arc", "arc-approach")


@dataclass(frozen=True)
class RewardConfig:
    goal_weight: float = 6.0  # alpha_1
    distraction_weight: float = 3.0  # alpha_2
    rotation_weight: float = 0.5  # alpha_3
    table_weight: float = 1.0  # alpha_4
    distraction_radius: float = 0.1  # beta_1, metres in the projected plane
    table_height: float = 0.0  # beta_2, metres
    legibility_weight: float = 0.0  # beyond the paper; 0 = Eq. 1 as published
    legibility_progress_weight: float = 0.0  # beyond the paper; W of r_prog (0 = off)
    legibility_progress_rule: str = "score"  # how r_prog pays a step (PROGRESS_RULES)
    legibility_rationality: float = 20.0  # the observer's beta, 1/m (LegibilityConfig's default)
    goal_distance_cap: float | None = None  # beyond the paper; metres, c of r_goal (None = Eq. 1's a1 * d_goal)
    shaping_discount: float = 0.95  # gamma of r_goal_shaping: the learner's (Table I's 0.95)
    goal_shaping_weight: float = 1.0  # k of r_goal_shaping: its pull, k * a1 per metre
    path_length_weight: float = 0.0  # beyond the paper; w_path of r_path, per metre the tool tip travels (0 = off)
    # beyond the paper; pay the progress term's step k at shaping_discount^-k (its return then
    # undiscounted from the start)
    progress_discount_compensation: bool = False
    progress_compensation_steps: int | None = None  # compensate the first N steps only (None: every step)
    goal_precision_weight: float = 0.0  # beyond the paper; w_prec of r_precision, per step on the goal (0 = off)
    goal_precision_radius: float = 0.03  # r_prec, metres: where the precision bonus falls to 0
    goal_precision_rule: str = "hold"  # how the bonus pays (PRECISION_RULES)
    goal_precision_final_steps: int = 25  # the "final" rule pays over the episode's last N steps (1 s)

    def __post_init__(self) -> None:
        if self.legibility_weight < 0 or self.legibility_progress_weight < 0:
            raise ValueError("the legibility weights must be >= 0 (0 = the term is off)")
        if self.legibility_progress_rule not in PROGRESS_RULES:
            raise ValueError(f"legibility_progress_rule must be one of {', '.join(PROGRESS_RULES)}, "
                             f"got {self.legibility_progress_rule!r}")
        if self.legibility_rationality <= 0:
            raise ValueError(f"legibility_rationality must be positive, got {self.legibility_rationality}")
        if self.goal_distance_cap is not None and not self.goal_distance_cap > 0:
            raise ValueError(f"goal_distance_cap must be positive metres or None (Eq. 1), got {self.goal_distance_cap}")
        if not 0 < self.shaping_discount <= 1:
            raise ValueError(f"shaping_discount must lie in (0, 1], got {self.shaping_discount}")
        if not self.goal_shaping_weight > 0:
            raise ValueError(f"goal_shaping_weight must be positive, got {self.goal_shaping_weight}")
        if self.goal_shaping_weight != 1.0 and self.goal_distance_cap is None:
            raise ValueError("goal_shaping_weight scales the capped goal term's shaping: it needs goal_distance_cap")
        if not self.path_length_weight >= 0:
            raise ValueError(f"path_length_weight must be >= 0 per metre (0 = off), got {self.path_length_weight}")
        if not self.goal_precision_weight >= 0:
            raise ValueError(f"goal_precision_weight must be >= 0 per step (0 = off), got {self.goal_precision_weight}")
        if not self.goal_precision_radius > 0:
            raise ValueError(f"goal_precision_radius must be positive metres, got {self.goal_precision_radius}")
        if self.goal_precision_rule not in PRECISION_RULES:
            raise ValueError(f"goal_precision_rule must be one of {', '.join(PRECISION_RULES)}, "
                             f"got {self.goal_precision_rule!r}")
        if self.goal_precision_final_steps < 1:
            raise ValueError(f"goal_precision_final_steps must be a positive number of steps, "
                             f"got {self.goal_precision_final_steps}")
        if self.progress_discount_compensation and not self.legibility_progress_weight:
            raise ValueError("progress_discount_compensation compensates the progress term's discount: it needs "
                             "legibility_progress_weight")
        if self.progress_compensation_steps is not None and (
                not self.progress_discount_compensation or self.progress_compensation_steps < 1):
            raise ValueError("progress_compensation_steps caps the progress term's discount compensation: it needs "
                             f"progress_discount_compensation and a positive number of steps, got "
                             f"{self.progress_compensation_steps}")

    @property
    def discounts_with_learner(self) -> bool:
        """Whether a term uses ``shaping_discount``, which must then be the learner's gamma: the
        capped goal term's shaping, or the progress term's discount compensation."""
        return self.goal_distance_cap is not None or self.progress_discount_compensation

    @property
    def needs_goal_belief(self) -> bool:
        """Whether a term needs the observer's belief (the env computes it only then)."""
        return bool(self.legibility_weight or self.legibility_progress_weight)


# Equal timing's minimum-jerk progress sigma(tau) on a grid of the time fraction tau: the start
# from which ``_time_fraction`` inverts it.
_TAU = np.linspace(0.0, 1.0, 4001)
_SIGMA = 10 * _TAU**3 - 15 * _TAU**4 + 6 * _TAU**5


def _time_fraction(done):
    """tau with minimum_jerk(tau) = ``done``. minimum_jerk(1 - u) = 1 - minimum_jerk(u), so the
    upper half is solved as the lower one; there tau is interpolated on the grid, except where
    sigma ~ 10 tau^3 makes a linear interpolation miss by far and Newton's method start on a flat
    slope (tau < 0.01): there it starts from the cube root. Newton's method then refines it."""
    done = np.asarray(done, float)
    lower = np.minimum(done, 1.0 - done)
    tau = np.where(lower < 1e-5, np.cbrt(lower / 10), np.interp(lower, _SIGMA, _TAU))
    for _ in range(3):
        slope = np.maximum(30 * tau**2 - 60 * tau**3 + 30 * tau**4, 1e-300)
        tau = np.clip(tau - (10 * tau**3 - 15 * tau**4 + 6 * tau**5 - lower) / slope, 0.0, 0.5)
    return np.where(done <= 0.5, tau, 1.0 - tau)


def _score_measure(done):
    """(M, the integral of M over [0, ``done``] d sigma) under the ``"score"`` rule, from one solve
    for tau: M = 2 tau - tau^2, and M(tau) sigma'(tau) = 60 tau^3 - 150 tau^4 + 120 tau^5 - 30 tau^6."""
    tau = _time_fraction(np.clip(done, 0.0, 1.0))
    return 2 * tau - tau**2, 15 * tau**4 - 30 * tau**5 + 20 * tau**6 - 30 / 7 * tau**7


def remaining_progress(rule: str, d_goal, start_d_goal: float, travelled=0.0):
    """rho, the share of the way still to go that a progress rule pays for reducing: d_goal over
    its start value, or for the arc rules 1 - s / (s + d_goal) with s the path ``travelled`` so far
    (for ``"arc-approach"``, ``approach_travel``'s; floats or arrays)."""
    d_goal = np.asarray(d_goal, float)
    if rule in ARC_RULES:
        travelled = np.asarray(travelled, float)
        return d_goal / np.maximum(travelled + d_goal, 1e-9)
    return d_goal / max(float(start_d_goal), 1e-6)


def approach_travel(d_goal, step_travel):
    """The path s the ``"arc-approach"`` rule counts after each sample: the cumulative travel of
    the steps that end closer to the goal than every sample before them (``d_goal`` per sample,
    the first the start; ``step_travel[k]`` the distance moved from sample k to k + 1)."""
    d_goal, step_travel = np.asarray(d_goal, float), np.asarray(step_travel, float)
    closer = d_goal[1:] < np.minimum.accumulate(d_goal)[:-1]
    return np.concatenate([[0.0], np.cumsum(np.where(closer, step_travel, 0.0))])


def progress_measure(done, rule: str = "score"):
    """M(sigma): the weight a progress rule gives the first ``done`` (sigma, in [0, 1]) of the
    progress towards the goal; M(0) = 0, M(1) = 1. Works on floats and arrays."""
    if rule in ("score", *ARC_RULES):
        return _score_measure(done)[0]
    if rule in ("trapezoid", "end"):
        return np.clip(done, 0.0, 1.0)
    raise ValueError(f"unknown progress rule {rule!r}; one of {', '.join(PROGRESS_RULES)}")


def progress_payment(rule: str, belief_before, belief_after, best_before, best_after):
    """(the belief a step's progress is paid at, the progress measure it makes) for a step whose
    smallest rho so far goes from ``best_before`` to ``best_after`` while the observer's belief goes
    from ``belief_before`` to ``belief_after`` (floats or arrays, one entry per step).

    ``"end"`` pays at ``belief_after``. The other rules take the belief as linear in the progress
    over the step and integrate it against M exactly: the trapezoidal rule where M is uniform,
    and, for ``"score"`` and the arc rules, close to ``belief_before`` on the steep first stretch, so that one long
    (fast) first step is not paid at the belief it ends with for progress M counts as early."""
    before, after = np.asarray(belief_before, float), np.asarray(belief_after, float)
    done_before, done_after = 1.0 - np.asarray(best_before, float), 1.0 - np.asarray(best_after, float)
    if rule not in ("score", *ARC_RULES):
        made = np.maximum(progress_measure(done_after, rule) - progress_measure(done_before, rule), 0.0)
        # "end" pays at the step's end; "trapezoid" (M uniform) weighs each end a half.
        return (after if rule == "end" else 0.5 * (before + after)), made
    measure_before, integral_before = _score_measure(done_before)
    measure_after, integral_after = _score_measure(done_after)
    made = np.maximum(measure_after - measure_before, 0.0)
    width = done_after - done_before
    with np.errstate(divide="ignore", invalid="ignore"):
        # The share of the step's measure that lies towards its end: the weight of belief_after.
        towards_end = (measure_after * width - (integral_after - integral_before)) / (width * made)
    # Below a micrometre of progress in a metre the difference above is rounding; M is as good as
    # linear over such a step (the half), and the step pays next to nothing anyway.
    towards_end = np.where((width > 1e-6) & (made > 0), np.clip(towards_end, 0.0, 1.0), 0.5)
    return before + towards_end * (after - before), made


def goal_precision_bonus(d_goal, config: RewardConfig):
    """B times its weight: ``goal_precision_weight`` on the goal, falling linearly to 0 at
    ``goal_precision_radius`` and 0 beyond it (floats or arrays); the ``"hold"`` rule's r_precision."""
    share = np.maximum(1.0 - np.asarray(d_goal, float) / config.goal_precision_radius, 0.0)
    value = config.goal_precision_weight * share
    return float(value) if np.ndim(value) == 0 else value


def indicator_penalty(x: float, threshold: float) -> float:
    """g(x, y) of Eq. 2: -1 when x <= y, else 0."""
    return -1.0 if x <= threshold else 0.0


def reward_from_quantities(d_goal: float, d_distract: float, e_rot: float, height: float,
                           config: RewardConfig = RewardConfig(), goal_belief: float | None = None,
                           progress: float | None = None, progress_belief: float | None = None,
                           previous_d_goal: float | None = None, step_travel: float | None = None,
                           step: int | None = None, previous_closest_d_goal: float | None = None,
                           steps_left: int | None = None) -> dict[str, float]:
    """Eq. 1 from its four raw quantities (the env computes them once per step and shares
    them with the observation), plus the legibility terms from the observer's ``goal_belief``
    when their weights are set; ``progress`` is the progress measure this step makes and
    ``progress_belief`` the belief it is paid at (``progress_payment``; ``goal_belief`` if None).
    With ``goal_distance_cap`` set, the goal term is capped and shaped from ``previous_d_goal``,
    the distance before the step; with ``path_length_weight`` set, the path term charges
    ``step_travel``, the distance the tool tip moved in the step; with
    ``progress_discount_compensation``, ``step`` (0 for the episode's first) sets the progress
    term's factor gamma^-step; under the ``"closest"`` precision rule ``previous_closest_d_goal`` is
    the smallest goal distance before the step, and under ``"final"`` ``steps_left`` is how many
    steps the episode has after this one (0 for its last)."""
    cap = config.goal_distance_cap
    extra: dict[str, float] = {}
    reward_goal = -config.goal_weight * (d_goal if cap is None else min(d_goal, cap))
    reward_distraction = config.distraction_weight * indicator_penalty(d_distract, config.distraction_radius)
    reward_rotation = -config.rotation_weight * e_rot
    reward_table = config.table_weight * indicator_penalty(height, config.table_height)
    terms = {
        "reward_goal": reward_goal,
        "reward_distraction": reward_distraction,
        "reward_rotation": reward_rotation,
        "reward_table": reward_table,
    }
    if cap is not None:
        if previous_d_goal is None:
            raise ValueError("the capped goal term needs the goal distance before the step")
        terms["reward_goal_shaping"] = config.goal_shaping_weight * config.goal_weight * (
            max(previous_d_goal - cap, 0.0) - config.shaping_discount * max(d_goal - cap, 0.0))
    if config.path_length_weight:
        if step_travel is None or step_travel < 0:
            raise ValueError(f"the path term needs the distance the tool tip moved in the step, got {step_travel}")
        terms["reward_path"] = -config.path_length_weight * step_travel
    if config.goal_precision_weight:
        if config.goal_precision_rule == "hold":
            terms["reward_goal_precision"] = goal_precision_bonus(d_goal, config)
        elif config.goal_precision_rule == "final":
            if steps_left is None or steps_left < 0:
                raise ValueError(f"the precision bonus's final rule needs the steps left in the episode, got {steps_left}")
            terms["reward_goal_precision"] = (goal_precision_bonus(d_goal, config)
                                              if steps_left < config.goal_precision_final_steps else 0.0)
        else:
            if previous_closest_d_goal is None:
                raise ValueError("the precision bonus's closest rule needs the smallest goal distance before the step")
            terms["reward_goal_precision"] = (goal_precision_bonus(min(previous_closest_d_goal, d_goal), config)
                                              - goal_precision_bonus(previous_closest_d_goal, config))
    if config.legibility_weight:
        if goal_belief is None:
            raise ValueError("the legibility term needs the observer's goal belief")
        terms["reward_legibility"] = config.legibility_weight * (goal_belief - 0.5)
    if config.legibility_progress_weight:
        if goal_belief is None or progress is None:
            raise ValueError("the progress legibility term needs the observer's goal belief and the step's progress")
        if progress < 0:
            raise ValueError(f"a step's progress cannot be negative, got {progress}")
        paid = goal_belief if progress_belief is None else progress_belief
        factor = 1.0
        if config.progress_discount_compensation:
            if step is None or step < 0:
                raise ValueError(f"the progress term's discount compensation needs the step's index, got {step}")
            capped = step if config.progress_compensation_steps is None else min(step, config.progress_compensation_steps)
            factor = config.shaping_discount ** -capped
            extra["progress_compensation"] = factor
        terms["reward_legibility_progress"] = config.legibility_progress_weight * (paid - 0.5) * progress * factor
    return {
        **terms,
        "reward": sum(terms.values()),
        "d_goal": d_goal, "d_distract": d_distract, "e_rot": e_rot, "tip_height": height,
        **({"goal_belief": goal_belief} if goal_belief is not None else {}),
        **({"progress": progress} if progress is not None else {}),
        **extra,
    }
