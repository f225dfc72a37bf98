"""A study, as the researcher writes it: a small TOML (or JSON) file.

The file names the conditions (planner x viewpoint), the scenarios the clips are filmed on,
how often each condition repeats, the ordering scheme, the texts (consent, instructions, end),
a practice clip, an attention-check clip, an optional post-questionnaire and the completion URL.
``study/default_study.toml`` is the paper's study (8 trials per participant, each condition on a
counterbalanced scenario variant; 32 study clips in the catalogue); ``study/paper_equal_timing.toml``
is the same study with every motion on one time law; ``load_study`` reads any other file.
"""

from __future__ import annotations

import json
import re
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

DEFAULT_STUDY_PATH = Path(__file__).with_name("default_study.toml")
STUDY_FILES_DIR = DEFAULT_STUDY_PATH.parent  # the shipped studies: paper (default), paper-equal-timing
ORDERINGS = ("latin_square", "shuffle", "fixed")
CLIP_FORMATS = ("mp4", "webm")
# native: each planner's own timing (the paper's study); equal: each planner's own path on one
# common time law (minimum-jerk arrival at arrival_seconds by arc length, then held), so that
# clips differ only in where the arm goes, not in how fast.
TIMINGS = ("native", "equal")
# Written in study texts as {clip_seconds}: replaced by the study's clip length.
CLIP_SECONDS_PLACEHOLDER = "{clip_seconds}"


def known_planners() -> tuple[str, ...]:
    """The planner names the registry ships (one source of truth: ``planners.registry``)."""
    from planners.registry import SHIPPED

    return tuple(SHIPPED)
SLUG_PATTERN = re.compile(r"^[a-z0-9][a-z0-9_-]{0,63}$")


class StudyDefinitionError(ValueError):
    """The study file is malformed; the message says which field and what is allowed."""


@dataclass(frozen=True)
class ScenarioSpec:
    """One filmed scene: goal and distraction on the table (metres), optionally mirrored
    left/right (y -> -y) and/or with goal and distraction exchanged."""

    goal: tuple[float, float, float]
    distraction: tuple[float, float, float]
    mirror: bool = False
    swap: bool = False
    name: str = ""

    def scenario(self, viewpoint: str):
        from robot.scenario import Scenario
        from robot.viewpoint import Viewpoint

        scenario = Scenario(self.goal, self.distraction, Viewpoint.parse(viewpoint))
        if self.mirror:
            scenario = scenario.mirrored()
        if self.swap:
            scenario = scenario.swapped()
        return scenario


@dataclass(frozen=True)
class ExtraClip:
    """The practice clip or the attention check: a planner, a viewpoint, a scene."""

    planner: str
    viewpoint: str
    scenario: ScenarioSpec
    position: int | None = None  # attention check: index among the study trials (None: middle)


@dataclass(frozen=True)
class Question:
    id: str
    label: str
    options: tuple[str, ...]
    required: bool = False


@dataclass(frozen=True)
class RenderSpec:
    width: int = 640
    height: int = 480
    fps: int = 30
    format: str = "mp4"


@dataclass(frozen=True)
class ClipChecks:
    """What ``legible clips build`` demands of every study clip before anyone watches it."""

    # Expert minus straight projected legibility on the clip's scene and view, both under the
    # study's timing: below this the scene cannot tell a legible motion from a straight one.
    min_legibility_gap: float = 0.1
    # An object counts as visible in a frame while at least this share of its first-frame
    # pixels shows (the arm covers none of it at the start pose).
    min_visible_fraction: float = 0.5
    # Visibility is checked until the tool tip comes this close to the goal as the observer sees
    # it (m): from there on the gripper is over the goal and covering it is what arriving looks
    # like. 7 cm = the gripper's footprint around the tip (4.5 cm, robot/assets/xarm6.xml) plus
    # the objects' radius (2.5 cm): seen from the top, SAC's gripper covers half the near goal
    # with its tip 5.1-5.4 cm away, 0.3 s (native) to 0.9 s (equal timing) before it lands. A
    # forearm covering an object from farther away (the check's reason) still fails.
    arrival_radius: float = 0.07


@dataclass(frozen=True)
class StudyDefinition:
    slug: str
    title: str
    planners: tuple[str, ...]
    viewpoints: tuple[str, ...]
    scenarios: tuple[ScenarioSpec, ...]
    repetitions: int = 1
    ordering: str = "latin_square"
    seed: int = 0
    consent: str = ""
    instructions: str = ""
    end_text: str = ""
    completion_url: str = ""
    completion_code: str = ""
    exclude_failed_attention: bool = True
    # Trials whose clip was started more than once (a reload during playback): listed, and
    # left out of the aggregates unless this is false.
    exclude_replayed: bool = True
    # Answers whose timing cannot have happened (see study.trials): listed, left out unless false.
    exclude_implausible_timing: bool = True
    # Aggregates count completed participants only unless this is true.
    include_partial: bool = False
    # Aggregates count people only unless this is true: then model participants (legible study
    # simulate) are counted with them. A results request's ?participants= overrides it.
    include_simulated: bool = False
    practice: ExtraClip | None = None
    attention: ExtraClip | None = None
    questionnaire: tuple[Question, ...] = ()
    render: RenderSpec = field(default_factory=RenderSpec)
    timing: str = "native"
    clip_seconds: float = 4.0  # every clip of the study lasts this long (motions held at their end)
    arrival_seconds: float = 2.4  # equal timing: when every motion arrives (the expert's native time)
    checks: ClipChecks = field(default_factory=ClipChecks)
    # planner -> keyword options its factory gets (``planners.base.make_planner``), for every
    # clip of that planner and for the scene check; e.g. the equal-timing study's expert plans
    # its path for the time law the clips play it with (``timing = "arc-length"``).
    planner_options: dict[str, dict[str, Any]] = field(default_factory=dict)

    def options_for(self, planner: str) -> dict[str, Any]:
        """The keyword options the study gives ``planner`` (none: the shipped planner as it is)."""
        return dict(self.planner_options.get(planner, {}))

    @property
    def conditions(self) -> list[tuple[str, str]]:
        return [(p, v) for p in self.planners for v in self.viewpoints]

    def slots(self) -> list[tuple[str, str, int]]:
        """(planner, viewpoint, repetition) of the study trials every participant gets: each
        condition ``repetitions`` times."""
        return [(p, v, r) for p, v in self.conditions for r in range(self.repetitions)]

    def base_variants(self) -> list[int]:
        """Scenario index of each slot for participant 0 (see ``study.design.base_variants``)."""
        from study.design import base_variants

        return base_variants(len(self.planners), len(self.viewpoints), self.repetitions, len(self.scenarios))

    def participant_clips(self, sequence: int) -> list[tuple[str, str, int, int]]:
        """(planner, viewpoint, take, scenario index) of the study clips participant number
        ``sequence`` sees, in slot order (before ordering). The variant of a slot is its base
        variant rotated by ``variant_shift(sequence)``: within a participant the variants are
        spread evenly over the conditions, across participants each condition is shown on
        every variant equally often. ``take`` tells apart the clips of one condition on one
        variant when a participant sees that pair more than once (repetitions > variants)."""
        from study.design import order_rows, variant_shift

        n = len(self.scenarios)
        slots = self.slots()
        shift = variant_shift(sequence, n, order_rows(len(slots), self.ordering))
        out: list[tuple[str, str, int, int]] = []
        seen: dict[tuple[str, str, int], int] = {}
        for (planner, viewpoint, _), base in zip(slots, self.base_variants(), strict=False):
            index = (base + shift) % n
            take = seen.get((planner, viewpoint, index), 0)
            seen[(planner, viewpoint, index)] = take + 1
            out.append((planner, viewpoint, take, index))
        return out

    def main_clips(self) -> list[tuple[str, str, int, int]]:
        """(planner, viewpoint, take, scenario index) of every study clip in the catalogue: every
        condition on every scenario variant (as many takes as a participant may need of one
        pair), so that whichever variant the rotation hands a participant exists."""
        takes: dict[tuple[str, str], int] = {}
        for planner, viewpoint, take, _ in self.participant_clips(0):
            takes[(planner, viewpoint)] = max(takes.get((planner, viewpoint), 0), take + 1)
        return [(planner, viewpoint, take, index) for planner, viewpoint in self.conditions
                for take in range(takes[(planner, viewpoint)]) for index in range(len(self.scenarios))]

    def to_dict(self) -> dict[str, Any]:
        return json.loads(json.dumps(asdict(self)))

    def public(self) -> dict[str, Any]:
        """What a participant's browser may see: texts and questions, never the design."""
        return {
            "slug": self.slug, "title": self.title, "consent": self.consent,
            "instructions": self.instructions, "end_text": self.end_text,
            "questionnaire": [asdict(q) for q in self.questionnaire],
        }


# ---------------------------------------------------------------------- parsing
def _require(data: dict, key: str, where: str):
    if key not in data:
        raise StudyDefinitionError(f"{where}: missing required field {key!r}")
    return data[key]


def _point(value: Any, where: str) -> tuple[float, float, float]:
    try:
        point = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        point = ()
    if len(point) != 3 or not all(abs(v) < 10 for v in point):
        raise StudyDefinitionError(f"{where} must be three coordinates in metres, like [0.6, 0.05, 0.01]; got {value!r}")
    x, y, z = point
    return x, y, z


def _scenario(data: dict, where: str) -> ScenarioSpec:
    if not isinstance(data, dict):
        raise StudyDefinitionError(f"{where} must be a table with goal and distraction")
    unknown = set(data) - {"goal", "distraction", "mirror", "swap", "name"}
    if unknown:
        raise StudyDefinitionError(f"{where}: unknown fields {sorted(unknown)}; allowed: goal, distraction, mirror, swap, name")
    return ScenarioSpec(_point(_require(data, "goal", where), f"{where}.goal"),
                        _point(_require(data, "distraction", where), f"{where}.distraction"),
                        bool(data.get("mirror", False)), bool(data.get("swap", False)), str(data.get("name", "")))


def _viewpoint(value: Any, where: str) -> str:
    from robot.viewpoint import Viewpoint

    try:
        Viewpoint.parse(str(value))
    except ValueError as err:
        raise StudyDefinitionError(f"{where}: {err}") from None
    return str(value)


def _planner(value: Any, where: str) -> str:
    if value not in known_planners():
        raise StudyDefinitionError(f"{where}: unknown planner {value!r}; choose from {', '.join(known_planners())}")
    return value


def _seconds(value: Any, where: str, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
        raise StudyDefinitionError(f"{where} must be a number of seconds in [{low:g}, {high:g}]; got {value!r}")
    return float(value)


def _flag(table: dict, key: str, default: bool = False) -> bool:
    value = table.get(key, default)
    if not isinstance(value, bool):
        raise StudyDefinitionError(f"[study].{key} must be true or false; got {value!r}")
    return value


def _checks(data: Any) -> ClipChecks:
    if not isinstance(data, dict):
        raise StudyDefinitionError("[checks] must be a table")
    unknown = set(data) - set(ClipChecks.__dataclass_fields__)
    if unknown:
        raise StudyDefinitionError(f"[checks]: unknown fields {sorted(unknown)}; allowed: "
                                   + ", ".join(ClipChecks.__dataclass_fields__))
    values = {}
    for name, value in data.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
            raise StudyDefinitionError(f"[checks].{name} must be a number in [0, 1]; got {value!r}")
        values[name] = float(value)
    return ClipChecks(**values)


def _planner_options(data: Any) -> dict[str, dict[str, Any]]:
    """[design.planner_options.<planner>] tables of scalar options (checked when the planner is
    built: an option the planner does not take fails the clip build with its message)."""
    if not isinstance(data, dict):
        raise StudyDefinitionError("[design.planner_options] must be a table of tables, one per planner")
    out: dict[str, dict[str, Any]] = {}
    for name, options in data.items():
        where = f"[design.planner_options.{name}]"
        _planner(name, where)
        if not isinstance(options, dict):
            raise StudyDefinitionError(f"{where} must be a table of options, like timing = \"arc-length\"")
        for key, value in options.items():
            if not isinstance(value, (bool, int, float, str)):
                raise StudyDefinitionError(f"{where}.{key} must be a number, a string or a boolean; got {value!r}")
        out[str(name)] = dict(options)
    return out


def _extra(data: dict | None, where: str) -> ExtraClip | None:
    if not data:
        return None
    position = data.get("position")
    if position is not None and (not isinstance(position, int) or position < 0):
        raise StudyDefinitionError(f"{where}.position must be a non-negative integer (index among the study trials)")
    return ExtraClip(_planner(data.get("planner", "straight"), f"{where}.planner"),
                     _viewpoint(data.get("viewpoint", "side"), f"{where}.viewpoint"),
                     _scenario(_require(data, "scenario", where), f"{where}.scenario"), position)


def parse_study(data: dict[str, Any]) -> StudyDefinition:
    study = data.get("study")
    if not isinstance(study, dict):
        raise StudyDefinitionError("the study file needs a [study] table")
    slug = str(_require(study, "slug", "[study]"))
    if not SLUG_PATTERN.match(slug):
        raise StudyDefinitionError(f"[study].slug {slug!r} must be lower-case letters, digits, '-' or '_' (at most 64)")
    design = data.get("design") or {}
    planners = tuple(_planner(p, "[design].planners") for p in design.get("planners", ["expert", "bc", "sac", "rlmix"]))
    viewpoints = tuple(_viewpoint(v, "[design].viewpoints") for v in design.get("viewpoints", ["side", "top"]))
    if not planners or not viewpoints:
        raise StudyDefinitionError("[design] needs at least one planner and one viewpoint")
    if len(set(planners)) != len(planners) or len(set(viewpoints)) != len(viewpoints):
        raise StudyDefinitionError("[design].planners and [design].viewpoints must not repeat an entry")
    scenarios = tuple(_scenario(s, f"[[design.scenarios]] #{i + 1}") for i, s in enumerate(design.get("scenarios", [])))
    if not scenarios:
        raise StudyDefinitionError("[design] needs at least one [[design.scenarios]] entry")
    repetitions = design.get("repetitions", 1)
    if not isinstance(repetitions, int) or not 1 <= repetitions <= 50:
        raise StudyDefinitionError("[design].repetitions must be an integer in [1, 50]")
    ordering = design.get("ordering", "latin_square")
    if ordering not in ORDERINGS:
        raise StudyDefinitionError(f"[design].ordering {ordering!r} is not one of {', '.join(ORDERINGS)}")
    timing = design.get("timing", "native")
    if timing not in TIMINGS:
        raise StudyDefinitionError(f"[design].timing {timing!r} is not one of {', '.join(TIMINGS)} (native: each "
                                   "planner's own timing; equal: every path on one common time law)")
    clip_seconds = _seconds(design.get("clip_seconds", 4.0), "[design].clip_seconds", 0.5, 60.0)
    arrival_seconds = _seconds(design.get("arrival_seconds", 2.4), "[design].arrival_seconds", 0.1, 60.0)
    if arrival_seconds > clip_seconds:
        raise StudyDefinitionError(f"[design].arrival_seconds ({arrival_seconds:g}) must not exceed "
                                   f"[design].clip_seconds ({clip_seconds:g})")
    text = data.get("text") or {}

    def study_text(key: str) -> str:
        return str(text.get(key, "")).replace(CLIP_SECONDS_PLACEHOLDER, f"{clip_seconds:g}")

    render = data.get("render") or {}
    spec = RenderSpec(int(render.get("width", 640)), int(render.get("height", 480)), int(render.get("fps", 30)),
                      str(render.get("format", "mp4")))
    if spec.format not in CLIP_FORMATS:
        raise StudyDefinitionError(f"[render].format must be one of {', '.join(CLIP_FORMATS)}")
    questions = []
    for i, q in enumerate(data.get("questionnaire", [])):
        where = f"[[questionnaire]] #{i + 1}"
        options = tuple(str(o) for o in _require(q, "options", where))
        if not options:
            raise StudyDefinitionError(f"{where}.options must list at least one answer")
        questions.append(Question(str(_require(q, "id", where)), str(_require(q, "label", where)), options,
                                  bool(q.get("required", False))))
    if len({q.id for q in questions}) != len(questions):
        raise StudyDefinitionError("[[questionnaire]] ids must be unique")
    url = str(study.get("completion_url", ""))
    if url and not url.startswith(("https://", "http://")):
        raise StudyDefinitionError("[study].completion_url must be an http(s) URL (use {code} for the completion code)")
    return StudyDefinition(
        slug=slug, title=str(study.get("title", slug)), planners=planners, viewpoints=viewpoints,
        scenarios=scenarios, repetitions=repetitions, ordering=ordering, seed=int(design.get("seed", 0)),
        consent=study_text("consent"), instructions=study_text("instructions"),
        end_text=study_text("end"), completion_url=url, completion_code=str(study.get("completion_code", "")),
        exclude_failed_attention=bool(study.get("exclude_failed_attention", True)),
        exclude_replayed=bool(study.get("exclude_replayed", True)),
        exclude_implausible_timing=bool(study.get("exclude_implausible_timing", True)),
        include_partial=bool(study.get("include_partial", False)),
        include_simulated=_flag(study, "include_simulated"),
        practice=_extra(data.get("practice"), "[practice]"), attention=_extra(data.get("attention"), "[attention]"),
        questionnaire=tuple(questions), render=spec, timing=timing, clip_seconds=clip_seconds,
        arrival_seconds=arrival_seconds, checks=_checks(data.get("checks") or {}),
        planner_options=_planner_options(design.get("planner_options") or {}),
    )


def load_study(path: str | Path | None = None) -> StudyDefinition:
    """Read a study file (.toml or .json); without a path, the shipped paper study."""
    path = Path(path) if path else DEFAULT_STUDY_PATH
    if not path.exists():
        raise StudyDefinitionError(f"study file {path} does not exist")
    try:
        data = json.loads(path.read_text()) if path.suffix == ".json" else tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as err:
        raise StudyDefinitionError(f"study file {path} is not valid {path.suffix[1:].upper()}: {err}") from None
    return parse_study(data)


def study_from_dict(data: dict[str, Any]) -> StudyDefinition:
    """Inverse of ``StudyDefinition.to_dict`` (the copy stored in the database)."""
    def scen(d):
        return ScenarioSpec(tuple(d["goal"]), tuple(d["distraction"]), d["mirror"], d["swap"], d["name"])

    def extra(d):
        return None if d is None else ExtraClip(d["planner"], d["viewpoint"], scen(d["scenario"]), d["position"])

    d = dict(data)
    d["planners"], d["viewpoints"] = tuple(d["planners"]), tuple(d["viewpoints"])
    d["scenarios"] = tuple(scen(s) for s in d["scenarios"])
    d["practice"], d["attention"] = extra(d["practice"]), extra(d["attention"])
    d["questionnaire"] = tuple(Question(q["id"], q["label"], tuple(q["options"]), q["required"]) for q in d["questionnaire"])
    d["render"] = RenderSpec(**d["render"])
    d["checks"] = ClipChecks(**d.get("checks", {}))  # stored before the checks existed: the defaults
    d.setdefault("planner_options", {})  # stored before planner options existed: none
    return StudyDefinition(**d)
