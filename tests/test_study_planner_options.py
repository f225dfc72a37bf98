"""A study's planner options ([design.planner_options.<planner>]): parsed and stored with the
study, part of each motion's identity, given to the planner for its clips and for the scene
check; and the equal-timing study's expert, planned for the study's time law, leaves the straight
reach the check's margin in every view and variant."""

from dataclasses import replace
from types import SimpleNamespace

import pytest
from study_helpers import fast_study

from planners.base import make_planner
from planners.demos import DemoLibrary
from study import clip_pipeline as pipeline
from study.clip_specs import clip_key, clip_specs
from study.definition import StudyDefinitionError, load_study, parse_study, study_from_dict

SCENE = {"goal": [0.6, 0.05, 0.01], "distraction": [0.4, -0.05, 0.01]}


def _study(options) -> dict:
    return {"study": {"slug": "s"}, "design": {"scenarios": [SCENE], "planner_options": options}}


def test_planner_options_are_parsed_checked_and_stored():
    parsed = parse_study(_study({"expert": {"timing": "arc-length", "effort_weight": 0.1}}))
    assert parsed.options_for("expert") == {"timing": "arc-length", "effort_weight": 0.1}
    assert parsed.options_for("sac") == {}
    assert study_from_dict(parsed.to_dict()) == parsed
    stored_before = parsed.to_dict()
    del stored_before["planner_options"]  # a study stored before planner options existed
    assert study_from_dict(stored_before) == replace(parsed, planner_options={})
    for options, message in (({"nobody": {"x": 1}}, "unknown planner"), ({"expert": 3}, "table of options"),
                             ({"expert": {"restarts": [1, 2]}}, "number, a string or a boolean")):
        with pytest.raises(StudyDefinitionError, match=message):
            parse_study(_study(options))
    with pytest.raises(StudyDefinitionError, match="table of tables"):
        parse_study(_study("arc-length"))


def test_planner_options_join_the_motion_identity_only_when_given():
    plain = fast_study()
    with_options = replace(plain, planner_options={"expert": {"timing": "arc-length"}})
    plain_specs, option_specs = clip_specs(plain), clip_specs(with_options)
    for a, b in zip(plain_specs, option_specs, strict=True):
        if a.planner == "expert":
            # another motion: not reused for the plain study's clip, and its own colour draw
            assert b.key == a.key + ('{"timing": "arc-length"}',) and b.motion_key != a.motion_key
        else:
            assert b.key == a.key and len(a.key) == 5  # studies without options keep their keys
    # a stored clip row maps back to the spec that made it, options included
    expert = next(s for s in option_specs if s.planner == "expert")
    row = SimpleNamespace(role=expert.role, planner=expert.planner, viewpoint=expert.viewpoint,
                          repetition=expert.repetition, scenario_json=expert.scenario_json,
                          planner_options=expert.planner_options)
    assert clip_key(row) == expert.key
    assert clip_key(SimpleNamespace(**{**vars(row), "planner_options": ""})) != expert.key


def test_an_expert_with_other_settings_plans_instead_of_replaying_the_default_recording():
    demo = DemoLibrary.load().get(0)
    assert make_planner("expert").plan(demo.scenario).metadata["demo_source"] == "recorded"
    planned = make_planner("expert", timing="arc-length").plan(demo.scenario)
    assert planned.metadata["demo_source"] == "optimized-on-demand"
    assert planned.metadata["expert_options"] == {"timing": "arc-length"}


@pytest.mark.slow
def test_equal_timing_study_scenes_tell_its_expert_from_the_straight_reach_in_every_view_and_variant():
    study = load_study("study/paper_equal_timing.toml")
    assert study.timing == "equal" and study.checks.min_legibility_gap >= 0.1
    expert = make_planner("expert", **study.options_for("expert"))
    default_expert, straight = make_planner("expert"), make_planner("straight")
    fps, shortfalls = study.render.fps, []
    for spec in study.scenarios:
        for view in study.viewpoints:
            scenario = spec.scenario(view)
            straight_shown = pipeline.study_timed(straight.plan(scenario), study)
            gap = pipeline.legibility_gap(pipeline.study_timed(expert.plan(scenario), study), straight_shown, fps)
            assert gap >= study.checks.min_legibility_gap, f"{spec.name} {view}: gap {gap:.3f}"
            default_gap = pipeline.legibility_gap(pipeline.study_timed(default_expert.plan(scenario), study),
                                                  straight_shown, fps)
            shortfalls.append(gap - default_gap)
    # why the study gives the expert its time law: the default expert's path, played on it, is less legible
    assert min(shortfalls) > 0.0
