"""Loading the study's planners, and saying how to produce one that does not load (the
catalogue builds the other conditions; ``legible serve`` and the results page name the fix)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from study.clip_specs import clip_specs
from study.definition import StudyDefinition

if TYPE_CHECKING:
    from planners.base import Planner

_HINTS = {
    "expert": "record the expert's demonstrations first: run `legible demos`",
    "bc": "train behaviour cloning on the expert's demonstrations: run `legible demos`, then `legible train bc`",
    "straight": "the straight-line planner ships with the code; reinstall the project (`pip install -e .`)",
}


def planner_hint(name: str) -> str:
    """How to produce planner ``name``'s artefacts: a SAC planner's own training command (its
    class's ``train_hint``), else the command for the demonstrations or the BC model."""
    from planners.registry import planner_class

    if name in _HINTS:  # without importing the planner (BC's module imports torch)
        return _HINTS[name]
    try:
        train_hint = getattr(planner_class(name), "train_hint", None)
    except (ValueError, ImportError):
        return ""
    if train_hint is None:
        return ""
    if name.startswith("rlmix"):
        return f"RL-Mix runs the SAC policy told the wrong viewpoint: run `{train_hint}`"
    return f"train the SAC policy: run `{train_hint}`"


class PlannerUnavailable(RuntimeError):
    def __init__(self, planner: str, reason: str):
        self.planner, self.reason = planner, reason
        self.hint = planner_hint(planner)
        super().__init__(f"planner {planner!r} is not available ({reason}); {self.hint}")


def load_planner(name: str, overrides: dict[str, Any] | None = None,
                 options: dict[str, Any] | None = None) -> Planner:
    """The planner called ``name`` built with ``options`` (the study's ``planner_options``), or
    the override given for it; PlannerUnavailable if it does not load, saying how to produce it."""
    if overrides and name in overrides:
        return overrides[name]
    from planners.base import make_planner

    try:
        return make_planner(name, **(options or {}))
    except Exception as err:  # noqa: BLE001  (any failure to load means: not available)
        raise PlannerUnavailable(name, f"{type(err).__name__}: {err}") from err


def missing_planners(definition: StudyDefinition, overrides: dict[str, Any] | None = None) -> dict[str, str]:
    """Planner name -> why it does not load and how to produce it, for the study's planners."""
    out = {}
    for name in dict.fromkeys(s.planner for s in clip_specs(definition)):
        try:
            load_planner(name, overrides, definition.options_for(name))
        except PlannerUnavailable as err:
            out[name] = str(err)
    return out
