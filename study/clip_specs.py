"""Every clip a study shows, as its design says: one ``ClipSpec`` per motion (role, planner,
viewpoint, take, scene). The catalogue renders each spec in both colour assignments; the shipped
clips are found by each spec's fingerprint (``study.shipped_clips``)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from study.definition import StudyDefinition


@dataclass(frozen=True)
class ClipSpec:
    role: str
    planner: str
    viewpoint: str
    repetition: int
    scenario_index: int
    scenario_name: str
    scenario_json: str
    planner_options: str = ""  # the study's options for the planner, as canonical JSON ("" = none)

    @property
    def condition(self) -> str:
        return f"{self.planner}/{self.viewpoint}"

    @property
    def key(self) -> tuple:
        """The motion's identity: a clip row with the same ``clip_key`` shows this motion. The
        planner options join it only when there are any, so a study without them keeps the keys
        (and colour assignments) its clips were built with."""
        base = (self.role, self.planner, self.viewpoint, self.repetition, self.scenario_json)
        return base + (self.planner_options,) if self.planner_options else base

    @property
    def motion_key(self) -> str:
        """The motion's identity as text (the colour secret's HMAC input, the checks' key)."""
        return json.dumps(list(self.key))

    @property
    def label(self) -> str:
        """For the researcher's report and log (never shown to participants)."""
        take = f" take {self.repetition + 1}" if self.repetition else ""
        return f"{self.role} {self.condition} on {self.scenario_name}{take}"


def clip_key(clip: Any) -> tuple:
    """The ``ClipSpec.key`` of the motion a stored clip row (``study.models.Clip``) shows."""
    base = (clip.role, clip.planner, clip.viewpoint, clip.repetition, clip.scenario_json)
    return base + (clip.planner_options,) if clip.planner_options else base


def options_json(definition: StudyDefinition, planner: str) -> str:
    options = definition.options_for(planner)
    return json.dumps(options, sort_keys=True) if options else ""


def clip_specs(definition: StudyDefinition) -> list[ClipSpec]:
    """Every clip of the study: the practice clip, the attention check and the study clips
    (every condition on every scenario variant; which of them a participant sees is
    ``StudyDefinition.participant_clips``). ``repetition`` holds the clip's take."""
    specs = []
    for role, extra in (("practice", definition.practice), ("attention", definition.attention)):
        if extra is not None:
            scenario = extra.scenario.scenario(extra.viewpoint)
            specs.append(ClipSpec(role, extra.planner, extra.viewpoint, 0, -1, extra.scenario.name or role,
                                  json.dumps(scenario.to_dict(), sort_keys=True),
                                  options_json(definition, extra.planner)))
    for planner, viewpoint, take, index in definition.main_clips():
        spec = definition.scenarios[index]
        scenario = spec.scenario(viewpoint)
        specs.append(ClipSpec("main", planner, viewpoint, take, index, spec.name or f"scenario-{index}",
                              json.dumps(scenario.to_dict(), sort_keys=True), options_json(definition, planner)))
    return specs
