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

    r_prog = W * (P(G* | S -> Q) - 0.5) * max(0, rho_best - rho),   rho = d_goal / d_goal(S)

with rho_best the smallest rho before this step (rho_best is then lowered to rho). Summed over an
episode it is W times the integral of (P - 0.5) over the progress towards the goal, each stretch of
progress paid once, at the belief the observer holds when the tool tip first makes it: a function
of the path's geometry and not of its speed (arriving faster earns nothing more, a path that moves
back and forth earns nothing for coming back), which is what legibility under equal timing
measures (its correlation with the equal-timing legibility to the goal is 0.98 over 240
held-out paths: six planners, 20 scenes, side and top). Progress made where the observer leans towards the distraction (P < 0.5)
costs reward. Every term is returned by name so the env can put it in ``info`` (as Gymnasium's
MuJoCo envs and MuJoCo Playground do).
"""

from __future__ import annotations

from dataclasses import dataclass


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
    legibility_rationality: float = 20.0  # the observer's beta, 1/m (LegibilityConfig's default)

    def __post_init__(self) -> None:
        if self.legibility_weight < 0 or self.legibility_progress_weight < 0:
            raise ValueError("the legibility weights must be >= 0 (0 = the term is off)")
        if self.legibility_rationality <= 0:
            raise ValueError(f"legibility_rationality must be positive, got {self.legibility_rationality}")

    @property
    def needs_goal_belief(self) -> bool:
        """Whether a term needs the observer's belief (the env computes it only then)."""
        return bool(self.legibility_weight or self.legibility_progress_weight)


def indicator_penalty(x: float, threshold: float) -> float:
    """g(x, y) of Eq. 2: -1 when x <= y, else 0."""
    return -1.0 if x <= threshold else 0.0


def reward_from_quantities(d_goal: float, d_distract: float, e_rot: float, height: float,
                           config: RewardConfig = RewardConfig(), goal_belief: float | None = None,
                           progress: float | None = None) -> dict[str, float]:
    """Eq. 1 from its four raw quantities (the env computes them once per step and shares
    them with the observation), plus the legibility terms from the observer's ``goal_belief``
    when their weights are set; ``progress`` is this step's max(0, rho_best - rho)."""
    reward_goal = -config.goal_weight * d_goal
    reward_distraction = config.distraction_weight * indicator_penalty(d_distract, config.distraction_radius)
    reward_rotation = -config.rotation_weight * e_rot
    reward_table = config.table_weight * indicator_penalty(height, config.table_height)
    terms = {
        "reward_goal": reward_goal,
        "reward_distraction": reward_distraction,
        "reward_rotation": reward_rotation,
        "reward_table": reward_table,
    }
    if config.legibility_weight:
        if goal_belief is None:
            raise ValueError("the legibility term needs the observer's goal belief")
        terms["reward_legibility"] = config.legibility_weight * (goal_belief - 0.5)
    if config.legibility_progress_weight:
        if goal_belief is None or progress is None:
            raise ValueError("the progress legibility term needs the observer's goal belief and the step's progress")
        if progress < 0:
            raise ValueError(f"progress is max(0, rho_best - rho) and cannot be negative, got {progress}")
        terms["reward_legibility_progress"] = config.legibility_progress_weight * (goal_belief - 0.5) * progress
    return {
        **terms,
        "reward": sum(terms.values()),
        "d_goal": d_goal, "d_distract": d_distract, "e_rot": e_rot, "tip_height": height,
        **({"goal_belief": goal_belief} if goal_belief is not None else {}),
        **({"progress": progress} if progress is not None else {}),
    }
