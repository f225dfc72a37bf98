"""The shipped planners, by name. Each entry is imported only when asked for, so a missing
optional artefact (say, an untrained SAC policy) never breaks the other planners."""

from __future__ import annotations

import importlib

from planners.base import register_planner

# name -> "module:factory"; the factory takes keyword options and returns a Planner.
SHIPPED = {
    "straight": "planners.straight:StraightPlanner",
    "expert": "planners.expert:ExpertReplayPlanner",
    "bc": "planners.bc:BCPlanner",
    "sac": "planners.sac:SACPlanner",
    "rlmix": "planners.sac:RLMixPlanner",
}


def _lazy(target: str):
    def factory(**kwargs):
        module_name, attr = target.split(":")
        return getattr(importlib.import_module(module_name), attr)(**kwargs)

    return factory


for _name, _target in SHIPPED.items():
    register_planner(_name, _lazy(_target))
