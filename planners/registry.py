"""The shipped planners, by name: the one list every command, the evaluation and the viewer derive
theirs from. Each entry is imported only when asked for, so a missing optional artefact (say, an
untrained SAC policy) never breaks the other planners."""

from __future__ import annotations

import importlib
from typing import Any

# name -> "module:factory"; the factory takes keyword options and returns a Planner.
SHIPPED = {
    "straight": "planners.straight:StraightPlanner",
    "expert": "planners.expert:ExpertReplayPlanner",
    "bc": "planners.bc:BCPlanner",
    "sac": "planners.sac:SACPlanner",
    "rlmix": "planners.sac:RLMixPlanner",
    # Beyond the paper: SAC with the legibility reward term (robot.reward), and its ablation.
    "sac-legible": "planners.sac:SACLegiblePlanner",
    "rlmix-legible": "planners.sac:RLMixLegiblePlanner",
    # SAC trained on continuous viewpoints (azimuth x elevation), for views beyond side and top.
    "sac-continuous": "planners.sac:SACContinuousPlanner",
}
PLANNER_NAMES = tuple(SHIPPED)


def build(name: str, **kwargs: Any) -> Any:
    """The planner called ``name``, built with ``kwargs`` (no limit check: see ``planners.base``)."""
    try:
        target = SHIPPED[name]
    except KeyError:
        raise ValueError(f"unknown planner {name!r}; choose from {', '.join(PLANNER_NAMES)}") from None
    module_name, attr = target.split(":")
    return getattr(importlib.import_module(module_name), attr)(**kwargs)
