"""The SAC planners beyond the paper: each runs seed 0 of its own kind of training run
(``planners.sac_runs.RUN_FOLDERS``), and has its RL-Mix (told the other viewpoint), except the
continuous-viewpoint policy, whose RL-Mix is not defined beyond side and top. An RL-Mix differs
from its SAC planner only in what it tells the policy, so ``ablation_of`` builds each from it."""

from __future__ import annotations

from typing import cast

from planners.sac import RLMixPlanner, SACPlanner
from planners.sac_runs import DATA, DEMOS_SUFFIX, RUN_FOLDERS

LEGIBLE_POLICY = DATA / RUN_FOLDERS["legible"] / "seed0" / "policy.zip"
LEGIBLE_TRAIN_HINT = "legible train sac --seed 0 --legibility-weight 4"
PROGRESS_POLICY = DATA / RUN_FOLDERS["legible-progress"] / "seed0" / "policy.zip"
PROGRESS_TRAIN_HINT = "legible train sac --seed 0 --legibility-progress-weight 100 --legibility-progress-rule end"
SCORE_POLICY = DATA / RUN_FOLDERS["legible-progress-score"] / "seed0" / "policy.zip"
SCORE_TRAIN_HINT = "legible train sac --seed 0 --legibility-progress-weight 150"
ARC_POLICY = DATA / RUN_FOLDERS["legible-progress-arc"] / "seed0" / "policy.zip"
ARC_TRAIN_HINT = "legible train sac --seed 0 --legibility-progress-weight 150 --legibility-progress-rule arc"
ARC_DEMOS_POLICY = DATA / (RUN_FOLDERS["legible-progress-arc"] + DEMOS_SUFFIX) / "seed0" / "policy.zip"
ARC_DEMOS_TRAIN_HINT = ARC_TRAIN_HINT + " --demos data/demos-views"
ARC_W300_DEMOS_POLICY = DATA / "sac-legible-arc-w300-demos" / "seed0" / "policy.zip"  # a second weight: --out
ARC_W300_DEMOS_TRAIN_HINT = ("legible train sac --seed 0 --legibility-progress-weight 300 --legibility-progress-rule arc "
                             "--demos data/demos-views --out data/sac-legible-arc-w300-demos/seed0")
UNDISCOUNTED_RUN = "sac-legible-arc-w300-demos-undiscounted25"  # --out: no default folder for it
UNDISCOUNTED_POLICY = DATA / UNDISCOUNTED_RUN / "seed0" / "policy.zip"
UNDISCOUNTED_TRAIN_HINT = ("legible train sac --seed 0 --eval-episodes 40 --legibility-progress-weight 300 "
                           "--legibility-progress-rule arc --undiscounted-progress --undiscounted-progress-steps 25 "
                           f"--demos data/demos-views --out data/{UNDISCOUNTED_RUN}/seed0 --steps 200000")


def continued_from_undiscounted(run: str, rule: str, options: str = "", weight: int = 300,
                                steps: int = 200_000, demos: str = "data/demos-views") -> str:
    """The second stage of a run begun from ``UNDISCOUNTED_RUN``'s 150K checkpoint (its first is
    UNDISCOUNTED_TRAIN_HINT to 150K): its reward with the progress ``rule`` at ``weight`` and
    ``options``, shown the ``demos`` library, to ``steps`` in all."""
    return (f"legible train sac --seed 0 --eval-episodes 40 --legibility-progress-weight {weight} "
            f"--legibility-progress-rule {rule} --undiscounted-progress --undiscounted-progress-steps 25 "
            f"{options + ' ' if options else ''}--demos {demos} --start-from data/{UNDISCOUNTED_RUN}/seed0 "
            f"--out data/{run}/seed0 --steps {steps}")


APPROACH_RUN = "sac-legible-arc-approach-w300-demos-undiscounted25"  # --out: started from UNDISCOUNTED_RUN
APPROACH_POLICY = DATA / APPROACH_RUN / "seed0" / "policy.zip"
APPROACH_TRAIN_HINT = continued_from_undiscounted(APPROACH_RUN, "arc-approach")
PRECISION_RUN = "sac-legible-arc-w300-demos-undiscounted25-precision"  # --out: started from UNDISCOUNTED_RUN
PRECISION_POLICY = DATA / PRECISION_RUN / "seed0" / "policy.zip"
PRECISION_TRAIN_HINT = continued_from_undiscounted(PRECISION_RUN, "arc", "--goal-precision-weight 2")
PRECISION_W05_RUN = "sac-legible-arc-w300-demos-undiscounted25-precision05"  # --out: started from UNDISCOUNTED_RUN
PRECISION_W05_POLICY = DATA / PRECISION_W05_RUN / "seed0" / "policy.zip"
PRECISION_W05_TRAIN_HINT = continued_from_undiscounted(PRECISION_W05_RUN, "arc", "--goal-precision-weight 0.5")
FOCUS_RUN = "sac-legible-arc-w300-demos-undiscounted25-focus"  # --out: started from UNDISCOUNTED_RUN
FOCUS_POLICY = DATA / FOCUS_RUN / "seed0" / "policy.zip"
FOCUS_TRAIN_HINT = continued_from_undiscounted(FOCUS_RUN, "arc", "--focus-fraction 0.5")
FOCUS_W450_RUN = "sac-legible-arc-w450-demos-undiscounted25-focus"  # --out: started from UNDISCOUNTED_RUN
FOCUS_W450_POLICY = DATA / FOCUS_W450_RUN / "seed0" / "policy.zip"
# The shipped run went to 200K and was resumed (its own buffer, exactly) to 250K: in one go here.
FOCUS_W450_TRAIN_HINT = continued_from_undiscounted(FOCUS_W450_RUN, "arc", "--focus-fraction 0.5", weight=450,
                                                    steps=250_000)
FOCUS_W450_PRECISION_RUN = FOCUS_W450_RUN + "-precision05"  # --out: started from UNDISCOUNTED_RUN
FOCUS_W450_PRECISION_POLICY = DATA / FOCUS_W450_PRECISION_RUN / "seed0" / "policy.zip"
# As FOCUS_W450_RUN, to 200K and resumed to 250K: in one go here.
FOCUS_W450_PRECISION_TRAIN_HINT = continued_from_undiscounted(
    FOCUS_W450_PRECISION_RUN, "arc", "--focus-fraction 0.5 --goal-precision-weight 0.5", weight=450, steps=250_000)
# As FOCUS_W450_PRECISION_RUN to 200K, shown the demonstrations with more near-base top scenes.
FOCUS_DEMOS_RUN = "sac-legible-arc-w450-demosfocus-undiscounted25-focus-precision05"  # --out: from UNDISCOUNTED_RUN
FOCUS_DEMOS_POLICY = DATA / FOCUS_DEMOS_RUN / "seed0" / "policy.zip"
FOCUS_DEMOS_TRAIN_HINT = continued_from_undiscounted(
    FOCUS_DEMOS_RUN, "arc", "--focus-fraction 0.5 --goal-precision-weight 0.5", weight=450,
    demos="data/demos-views-focus")
# On LegibleReach-v2 from scratch: the focus-demos reward with the bonus paid over the last second only.
V2_FINAL_RUN = "sac-legible-arc-w450-demosfocus-undiscounted25-focus-final2-v2"  # --out: no default folder
V2_FINAL_POLICY = DATA / V2_FINAL_RUN / "seed0" / "policy.zip"
V2_FINAL_TRAIN_HINT = ("legible train sac --seed 0 --env-version v2 --eval-episodes 40 --legibility-progress-weight 450 "
                       "--legibility-progress-rule arc --undiscounted-progress --undiscounted-progress-steps 25 "
                       "--focus-fraction 0.5 --goal-precision-weight 2 --goal-precision-rule final "
                       f"--demos data/demos-views-focus --out data/{V2_FINAL_RUN}/seed0 --steps 150000")
CLOSEST_RUN = "sac-legible-arc-w300-demos-undiscounted25-closest"  # --out: started from UNDISCOUNTED_RUN
CLOSEST_POLICY = DATA / CLOSEST_RUN / "seed0" / "policy.zip"
CLOSEST_TRAIN_HINT = continued_from_undiscounted(CLOSEST_RUN, "arc",
                                                 "--goal-precision-weight 10 --goal-precision-rule closest")
CAPPED_POLICY = DATA / (RUN_FOLDERS["legible-progress-arc-goal-cap"] + DEMOS_SUFFIX) / "seed0" / "policy.zip"
CAPPED_TRAIN_HINT = ("legible train sac --seed 0 --gamma 0.99 --legibility-progress-weight 150 "
                     "--legibility-progress-rule arc --goal-distance-cap 0.02 --demos data/demos-views")
CONTINUOUS_POLICY = DATA / RUN_FOLDERS["continuous"] / "seed0" / "policy.zip"
CONTINUOUS_TRAIN_HINT = "legible train sac --seed 0 --continuous-views"
CONTINUOUS_LEGIBLE_RUN = "sac-continuous-arc-w150-demos"  # --out: the progress term at W = 150 has no default folder
CONTINUOUS_LEGIBLE_POLICY = DATA / CONTINUOUS_LEGIBLE_RUN / "seed0" / "policy.zip"
CONTINUOUS_LEGIBLE_TRAIN_HINT = ("legible train sac --seed 0 --continuous-views --eval-episodes 40 "
                                 "--legibility-progress-weight 150 --legibility-progress-rule arc "
                                 "--demos data/demos-views --demo-viewpoints all "
                                 f"--out data/{CONTINUOUS_LEGIBLE_RUN}/seed0 --steps 200000")


class SACLegiblePlanner(SACPlanner):
    """SAC trained with the legibility reward term beside Eq. 1 (beyond the paper,
    ``RewardConfig.legibility_weight``), on LegibleReach-v1."""

    name = "sac-legible"
    default_policy = LEGIBLE_POLICY
    train_hint = LEGIBLE_TRAIN_HINT


class SACLegibleProgressPlanner(SACPlanner):
    """SAC trained with the legibility term paid per unit of progress beside Eq. 1 (beyond the
    paper, ``RewardConfig.legibility_progress_weight``), by the term's first rule (``"end"``: the
    belief at each step's end, progress weighted uniformly), on LegibleReach-v1."""

    name = "sac-progress"
    default_policy = PROGRESS_POLICY
    train_hint = PROGRESS_TRAIN_HINT


class SACScorePlanner(SACPlanner):
    """SAC trained with the progress legibility term under its default rule (``"score"``:
    progress weighted as legibility under equal timing weights it, the belief integrated against
    that weight over each step; weight 150) beside Eq. 1, on LegibleReach-v1 (beyond the paper)."""

    name = "sac-score"
    default_policy = SCORE_POLICY
    train_hint = SCORE_TRAIN_HINT


class SACArcPlanner(SACPlanner):
    """SAC trained with the progress legibility term under the rule ``"arc"`` (progress measured
    along the path travelled, as equal timing measures it; weight 150) beside Eq. 1, on
    LegibleReach-v1 (beyond the paper)."""

    name = "sac-arc"
    default_policy = ARC_POLICY
    train_hint = ARC_TRAIN_HINT


class SACArcDemosPlanner(SACPlanner):
    """``sac-arc``'s reward, with the expert's demonstrations replayed into half of every batch
    (``planners.sac_demos``; beyond the paper)."""

    name = "sac-arc-demos"
    default_policy = ARC_DEMOS_POLICY
    train_hint = ARC_DEMOS_TRAIN_HINT


class SACArcW300DemosPlanner(SACPlanner):
    """``sac-arc-demos`` with the progress term at twice the weight (W = 300): Eq. 1's charge by
    the second kept, the expert's kind of path paid twice as much (beyond the paper)."""

    name = "sac-arc-w300-demos"
    default_policy = ARC_W300_DEMOS_POLICY
    train_hint = ARC_W300_DEMOS_TRAIN_HINT


class SACUndiscountedPlanner(SACPlanner):
    """``sac-arc-w300-demos`` with the progress term undiscounted over the first 25 steps
    (``RewardConfig.progress_discount_compensation``, ``progress_compensation_steps`` 25): step k's
    progress paid at gamma^-min(k, 25), so that the learner's discount does not weigh the path's
    early progress above its middle (beyond the paper)."""

    name = "sac-undiscounted"
    default_policy = UNDISCOUNTED_POLICY
    train_hint = UNDISCOUNTED_TRAIN_HINT


class SACApproachPlanner(SACPlanner):
    """``sac-undiscounted`` with the progress term's ``"arc-approach"`` rule: the path counted as
    progress only where the tool tip comes closer to the goal than ever, so that jitter or a loop
    beside the goal is not paid again (beyond the paper). Trained from ``sac-undiscounted``'s 150K
    checkpoint, its 150K buffered transitions paid again under the new rule
    (``planners.reward_relabel``), 50K steps more (200K in all, as ``sac-undiscounted``)."""

    name = "sac-approach"
    default_policy = APPROACH_POLICY
    train_hint = APPROACH_TRAIN_HINT


class SACPrecisionPlanner(SACPlanner):
    """``sac-undiscounted`` with a bonus for holding the tool tip on the goal
    (``RewardConfig.goal_precision_weight`` 2 a step, linear to 0 at 3 cm), where Eq. 1's goal term
    pulls too weakly to settle it (beyond the paper). Trained from ``sac-undiscounted``'s 150K
    checkpoint, its 150K buffered transitions paid again with the bonus
    (``planners.reward_relabel``), 50K steps more (200K in all, as ``sac-undiscounted``)."""

    name = "sac-precision"
    default_policy = PRECISION_POLICY
    train_hint = PRECISION_TRAIN_HINT


class SACPrecisionW05Planner(SACPlanner):
    """``sac-precision`` with the bonus at a quarter of the weight (0.5 a step, linear to 0 at
    3 cm): less paid for arriving early, for a middle point between ``sac-undiscounted``'s
    legibility and ``sac-precision``'s precision (beyond the paper). Trained as ``sac-precision``."""

    name = "sac-precision-w05"
    default_policy = PRECISION_W05_POLICY
    train_hint = PRECISION_W05_TRAIN_HINT


class SACFocusPlanner(SACPlanner):
    """``sac-undiscounted`` continued with half of the top-view scenes drawn with the goal near the
    base (goal x 0.25-0.40 m, ``ScenarioSampling.focus_fraction``), where its top-view legibility
    trails the expert's (beyond the paper). Trained from ``sac-undiscounted``'s 150K checkpoint
    and buffer (the reward unchanged), 50K steps more (200K in all)."""

    name = "sac-focus"
    default_policy = FOCUS_POLICY
    train_hint = FOCUS_TRAIN_HINT


class SACFocusW450Planner(SACPlanner):
    """``sac-focus`` with the progress term weighed half as much again (W = 450 instead of 300),
    so that how early the observer can tell the goal counts for more against Eq. 1's other terms
    (beyond the paper). Trained from ``sac-undiscounted``'s 150K checkpoint, its buffered
    transitions paid again at the new weight (``planners.reward_relabel``), 100K steps more
    (250K in all; ``sac-focus`` stops at 200K)."""

    name = "sac-focus-w450"
    default_policy = FOCUS_W450_POLICY
    train_hint = FOCUS_W450_TRAIN_HINT


class SACFocusW450PrecisionPlanner(SACPlanner):
    """``sac-focus-w450`` with ``sac-precision-w05``'s bonus for holding the tool tip on the goal
    (w_prec = 0.5 within 3 cm), so that the heavier progress term keeps the precision at the goal
    (beyond the paper). Trained as ``sac-focus-w450``, all three changes in the one second stage
    from ``sac-undiscounted``'s 150K checkpoint (its buffer paid again under the new reward)."""

    name = "sac-focus-w450-precision"
    default_policy = FOCUS_W450_PRECISION_POLICY
    train_hint = FOCUS_W450_PRECISION_TRAIN_HINT


class SACFocusDemosPlanner(SACPlanner):
    """``sac-focus-w450-precision`` (to 200K) shown demonstrations of more near-base top-view
    scenes (``data/demos-views-focus``: 72 of its 100 top goals at x < 0.40 m, 29 in
    ``data/demos-views``), where its top view trailed the expert (beyond the paper). Trained from
    ``sac-undiscounted``'s 150K checkpoint, its buffer paid again under the new reward, 50K steps."""

    name = "sac-focus-demos"
    default_policy = FOCUS_DEMOS_POLICY
    train_hint = FOCUS_DEMOS_TRAIN_HINT


class SACV2FinalPlanner(SACPlanner):
    """SAC on ``LegibleReach-v2`` (the episode's time observed) with ``sac-focus-demos``' reward
    and scenes, but the precision bonus paid over the episode's last second only (the ``"final"``
    rule, w_prec = 2 within 3 cm), so that it pays for where the tool tip settles and not for
    arriving early (beyond the paper). Trained from scratch, in one stage; its v2 policy cannot run
    on v1 (one input more)."""

    name = "sac-v2-final"
    default_policy = V2_FINAL_POLICY
    train_hint = V2_FINAL_TRAIN_HINT


class SACClosestPlanner(SACPlanner):
    """``sac-precision`` with the bonus paid once, for each new closest approach to the goal
    (``goal_precision_rule="closest"``, weight 10 within 3 cm), so that it pays for how close
    the path comes and not for arriving early (beyond the paper). Trained as ``sac-precision``."""

    name = "sac-closest"
    default_policy = CLOSEST_POLICY
    train_hint = CLOSEST_TRAIN_HINT


class SACCappedPlanner(SACPlanner):
    """``sac-arc-demos`` with Eq. 1's goal term capped at 2 cm and shaped
    (``RewardConfig.goal_distance_cap``) and gamma 0.99, so that neither the goal term nor the
    discount charges a longer, more legible path by the second (beyond the paper)."""

    name = "sac-capped"
    default_policy = CAPPED_POLICY
    train_hint = CAPPED_TRAIN_HINT


class SACContinuousPlanner(SACPlanner):
    """SAC (Eq. 1, LegibleReach-v1) trained on viewpoints drawn over azimuth and elevation
    (``robot.viewpoint.ViewpointRange``) instead of side and top: the policy to run from a
    viewpoint the two-view policy never saw."""

    name = "sac-continuous"
    default_policy = CONTINUOUS_POLICY
    train_hint = CONTINUOUS_TRAIN_HINT


class SACContinuousLegiblePlanner(SACPlanner):
    """``sac-arc-demos``' reward (the progress term, rule ``"arc"``, W = 150) learnt on viewpoints
    drawn over azimuth and elevation, with the expert's demonstrations from side, top and 400
    drawn viewpoints replayed into half of every batch: the policy that is legible from a
    viewpoint the two-view policies never saw (beyond the paper)."""

    name = "sac-continuous-legible"
    default_policy = CONTINUOUS_LEGIBLE_POLICY
    train_hint = CONTINUOUS_LEGIBLE_TRAIN_HINT


def ablation_of(planner: type[SACPlanner], class_name: str) -> type[RLMixPlanner]:
    """The RL-Mix of the SAC planner ``planner`` (``sac-x`` -> ``rlmix-x``): the same policy and
    training hint, told the other viewpoint. ``class_name`` is the registry's name for it."""
    namespace = {"name": "rlmix" + planner.name.removeprefix("sac"), "default_policy": planner.default_policy,
                 "train_hint": planner.train_hint, "__module__": __name__, "__qualname__": class_name,
                 "__doc__": f"``{planner.name}``'s ablation: told the other viewpoint."}
    return cast(type[RLMixPlanner], type(class_name, (RLMixPlanner,), namespace))


RLMixLegiblePlanner = ablation_of(SACLegiblePlanner, "RLMixLegiblePlanner")
RLMixLegibleProgressPlanner = ablation_of(SACLegibleProgressPlanner, "RLMixLegibleProgressPlanner")
RLMixScorePlanner = ablation_of(SACScorePlanner, "RLMixScorePlanner")
RLMixArcPlanner = ablation_of(SACArcPlanner, "RLMixArcPlanner")
RLMixArcDemosPlanner = ablation_of(SACArcDemosPlanner, "RLMixArcDemosPlanner")
RLMixArcW300DemosPlanner = ablation_of(SACArcW300DemosPlanner, "RLMixArcW300DemosPlanner")
RLMixUndiscountedPlanner = ablation_of(SACUndiscountedPlanner, "RLMixUndiscountedPlanner")
RLMixApproachPlanner = ablation_of(SACApproachPlanner, "RLMixApproachPlanner")
RLMixPrecisionPlanner = ablation_of(SACPrecisionPlanner, "RLMixPrecisionPlanner")
RLMixPrecisionW05Planner = ablation_of(SACPrecisionW05Planner, "RLMixPrecisionW05Planner")
RLMixFocusPlanner = ablation_of(SACFocusPlanner, "RLMixFocusPlanner")
RLMixFocusW450Planner = ablation_of(SACFocusW450Planner, "RLMixFocusW450Planner")
RLMixFocusW450PrecisionPlanner = ablation_of(SACFocusW450PrecisionPlanner, "RLMixFocusW450PrecisionPlanner")
RLMixFocusDemosPlanner = ablation_of(SACFocusDemosPlanner, "RLMixFocusDemosPlanner")
RLMixV2FinalPlanner = ablation_of(SACV2FinalPlanner, "RLMixV2FinalPlanner")
RLMixClosestPlanner = ablation_of(SACClosestPlanner, "RLMixClosestPlanner")
RLMixCappedPlanner = ablation_of(SACCappedPlanner, "RLMixCappedPlanner")
