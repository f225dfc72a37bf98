"""The shipped planners, by name: the one list every command, the evaluation and the viewer derive
theirs from. Each entry is imported only when asked for, so a missing optional artefact (say, an
untrained SAC policy) never breaks the other planners.

Every planner class says which shipped files its motions depend on (``artefacts()``: its
recorded or trained artefacts at their default paths; none for pure code), so that the shipped
clips' fingerprint (``study.shipped_clips``) follows a retrained planner without a list of its own.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

# name -> "module:factory"; the factory takes keyword options and returns a Planner.
SHIPPED = {
    "straight": "planners.straight:StraightPlanner",
    "expert": "planners.expert:ExpertReplayPlanner",
    "bc": "planners.bc:BCPlanner",
    "sac": "planners.sac:SACPlanner",
    "rlmix": "planners.sac:RLMixPlanner",
    # Beyond the paper: SAC with the legibility reward term (robot.reward), and its ablation.
    "sac-legible": "planners.sac_variants:SACLegiblePlanner",
    "rlmix-legible": "planners.sac_variants:RLMixLegiblePlanner",
    # ... with the legibility term paid per unit of progress instead of per step, and its ablation.
    "sac-progress": "planners.sac_variants:SACLegibleProgressPlanner",
    "rlmix-progress": "planners.sac_variants:RLMixLegibleProgressPlanner",
    # ... the same term with progress weighted as the legibility score weights it under equal
    # timing (its default rule, "score"), and its ablation.
    "sac-score": "planners.sac_variants:SACScorePlanner",
    "rlmix-score": "planners.sac_variants:RLMixScorePlanner",
    # ... the same term with progress measured along the path travelled (rule "arc"), as equal
    # timing measures it, and its ablation.
    "sac-arc": "planners.sac_variants:SACArcPlanner",
    "rlmix-arc": "planners.sac_variants:RLMixArcPlanner",
    # ... the same reward, learnt with the expert's demonstrations in half of every batch.
    "sac-arc-demos": "planners.sac_variants:SACArcDemosPlanner",
    "rlmix-arc-demos": "planners.sac_variants:RLMixArcDemosPlanner",
    # ... the same with the progress term at weight 300.
    "sac-arc-w300-demos": "planners.sac_variants:SACArcW300DemosPlanner",
    "rlmix-arc-w300-demos": "planners.sac_variants:RLMixArcW300DemosPlanner",
    # ... the same with the progress term undiscounted over its first 25 steps.
    "sac-undiscounted": "planners.sac_variants:SACUndiscountedPlanner",
    "rlmix-undiscounted": "planners.sac_variants:RLMixUndiscountedPlanner",
    # ... the same, its progress term's path counted only where the tool tip comes closer than ever
    # (the "arc-approach" rule: jitter beside the goal is not paid again).
    "sac-approach": "planners.sac_variants:SACApproachPlanner",
    "rlmix-approach": "planners.sac_variants:RLMixApproachPlanner",
    # ... the same (rule "arc"), with a bonus for holding the tool tip within 3 cm of the goal.
    "sac-precision": "planners.sac_variants:SACPrecisionPlanner",
    "rlmix-precision": "planners.sac_variants:RLMixPrecisionPlanner",
    # ... the same bonus at a quarter of the weight (0.5 a step).
    "sac-precision-w05": "planners.sac_variants:SACPrecisionW05Planner",
    "rlmix-precision-w05": "planners.sac_variants:RLMixPrecisionW05Planner",
    # sac-undiscounted continued with half the top-view scenes' goals drawn near the base.
    "sac-focus": "planners.sac_variants:SACFocusPlanner",
    "rlmix-focus": "planners.sac_variants:RLMixFocusPlanner",
    "sac-focus-w450": "planners.sac_variants:SACFocusW450Planner",
    "rlmix-focus-w450": "planners.sac_variants:RLMixFocusW450Planner",
    "sac-focus-w450-precision": "planners.sac_variants:SACFocusW450PrecisionPlanner",
    "rlmix-focus-w450-precision": "planners.sac_variants:RLMixFocusW450PrecisionPlanner",
    # ... to 200K, shown demonstrations of more near-base top-view scenes (data/demos-views-focus).
    "sac-focus-demos": "planners.sac_variants:SACFocusDemosPlanner",
    "rlmix-focus-demos": "planners.sac_variants:RLMixFocusDemosPlanner",
    # On LegibleReach-v2 (time observed), the precision bonus paid over the last second only.
    "sac-v2-final": "planners.sac_variants:SACV2FinalPlanner",
    "rlmix-v2-final": "planners.sac_variants:RLMixV2FinalPlanner",
    # ... the same bonus paid once per new closest approach (not for arriving early).
    "sac-closest": "planners.sac_variants:SACClosestPlanner",
    "rlmix-closest": "planners.sac_variants:RLMixClosestPlanner",
    # ... with the goal term capped at 2 cm and shaped, and gamma 0.99: time no longer trades
    # against legibility (robot.reward's goal_distance_cap).
    "sac-capped": "planners.sac_variants:SACCappedPlanner",
    "rlmix-capped": "planners.sac_variants:RLMixCappedPlanner",
    # SAC trained on continuous viewpoints (azimuth x elevation), for views beyond side and top.
    "sac-continuous": "planners.sac_variants:SACContinuousPlanner",
    # ... with sac-arc-demos' legibility term and demonstrations from every viewpoint drawn.
    "sac-continuous-legible": "planners.sac_variants:SACContinuousLegiblePlanner",
}
PLANNER_NAMES = tuple(SHIPPED)


def planner_class(name: str) -> Any:
    """The class (factory) of the planner called ``name``, imported now."""
    try:
        target = SHIPPED[name]
    except KeyError:
        raise ValueError(f"unknown planner {name!r}; choose from {', '.join(PLANNER_NAMES)}") from None
    module_name, attr = target.split(":")
    return getattr(importlib.import_module(module_name), attr)


def build(name: str, **kwargs: Any) -> Any:
    """The planner called ``name``, built with ``kwargs`` (no limit check: see ``planners.base``)."""
    return planner_class(name)(**kwargs)


def artefacts(name: str) -> tuple[Path, ...]:
    """The shipped files (or folders) the motions of planner ``name`` depend on, as it loads them
    by default; () for a planner that is pure code. Nothing is loaded: the paths may not exist."""
    return tuple(Path(path) for path in planner_class(name).artefacts())
