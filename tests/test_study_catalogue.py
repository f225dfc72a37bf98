"""The clip catalogue: opaque ids, the truth only in the database, both colour assignments, one
clip length, reuse and forced rebuilds, missing planners, checks that refuse weak clips."""

import json
from dataclasses import replace

import numpy as np
import pytest
from sqlmodel import Session, select
from study_helpers import fast_study, straight_planners

from planners.registry import planner_class
from robot.clip_pixels import colour_mask
from robot.render import OBJECT_PALETTE, probe_clip, read_clip_frames
from study import catalogue, planner_loading
from study.catalogue import build_catalogue
from study.clip_specs import clip_specs
from study.db import make_engine
from study.definition import ScenarioSpec, known_planners
from study.models import Clip

LEAKS = [b"expert", b"bc", b"sac", b"rlmix", b"straight", b"side", b"top", b"goal", b"distraction", b"planner"]
SECRET = "a deployment's colour secret"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("catalogue")
    engine = make_engine(f"sqlite:///{root / 'study.db'}")
    # Two of the four scenario variants: every structural check holds per variant, and each one
    # more costs eight clips.
    study = fast_study(planners=("expert", "sac"), scenarios=fast_study().scenarios[:2])
    report = build_catalogue(engine, study, root / "clips", planners=straight_planners(1.0), color_secret=SECRET,
                             workers=2, shipped_dir=None)
    return engine, study, root, report


def _clips(engine, active=True):
    with Session(engine) as session:
        return list(session.exec(select(Clip).where(Clip.active == active)))  # noqa: E712


def test_every_motion_is_rendered_in_both_colour_assignments_under_opaque_ids(built):
    engine, study, root, report = built
    motions = len(clip_specs(study))
    # Every condition (2 planners x 2 viewpoints) on every one of the 2 scenario variants, plus
    # the practice clip and the attention check; each in two colour assignments.
    assert motions == 2 * 2 * 2 + 2 and not report.missing and not report.refused
    assert len(report.built) == 2 * motions and len(report.checks) == motions
    clips = _clips(engine)
    assert {c.role for c in clips} == {"main", "practice", "attention"}
    pairs = {}
    for clip in clips:
        pairs.setdefault(clip.motion_id, []).append(clip)
    assert len(pairs) == motions
    for pair in pairs.values():
        a, b = sorted(pair, key=lambda c: c.color_assignment)
        assert (a.color_assignment, b.color_assignment) == (0, 1)
        assert (a.goal_color, a.distraction_color) == (b.distraction_color, b.goal_color)
        assert a.id != b.id and a.filename != b.filename
        assert (a.planner, a.viewpoint, a.scenario_json, a.role) == (b.planner, b.viewpoint, b.scenario_json, b.role)
    assert sorted((c.planner, c.viewpoint, c.scenario_index) for c in clips if c.role == "main"
                  and c.color_assignment == 0) == sorted((p, v, i) for p, v in study.conditions for i in range(2))
    names = [s.name for s in study.scenarios]
    for clip in clips:
        if clip.role == "main":
            assert clip.scenario_name == names[clip.scenario_index]
            assert json.loads(clip.scenario_json) == study.scenarios[clip.scenario_index].scenario(clip.viewpoint).to_dict()
        assert clip.filename == f"{clip.id}.mp4" and len(clip.id) == 16 and clip.timing == "native"
        assert not any(word in clip.filename.lower().encode() for word in LEAKS)
        assert {clip.goal_color, clip.distraction_color} == set(OBJECT_PALETTE)
        data = (root / "clips" / clip.filename).read_bytes()
        for word in (b"expert", b"straight", b"planner", b"Lavf", b"viewpoint"):
            assert word not in data


def test_every_clip_lasts_the_study_clip_length(built):
    engine, study, root, _ = built
    # The planners' motions last 1 s; every clip is held at the final pose to 4 s.
    for clip in _clips(engine):
        probe = probe_clip(root / "clips" / clip.filename)
        assert (probe["width"], probe["height"]) == (160, 128)
        assert clip.duration == pytest.approx(study.clip_seconds) == pytest.approx(probe["duration"])
        assert clip.frames == probe["frames"] == round(study.clip_seconds * study.render.fps)


def _centroid(frame, colour):
    ys, xs = np.nonzero(colour_mask(frame, OBJECT_PALETTE[colour]))
    assert len(xs) > 3, f"no {colour} object in the frame"
    return np.array([xs.mean(), ys.mean()])


def test_clip_pixels_show_both_objects_and_the_goal_colour_where_the_goal_lies(built):
    engine, _, root, _ = built
    clip = next(c for c in _clips(engine) if c.role == "main" and c.viewpoint == "top" and c.color_assignment == 0)
    twin = next(c for c in _clips(engine) if c.motion_id == clip.motion_id and c.color_assignment == 1)
    first = read_clip_frames(root / "clips" / clip.filename)[0][0]
    first_twin = read_clip_frames(root / "clips" / twin.filename)[0][0]
    # Both objects show in both files, and the goal's colour sits at the same place in both:
    # the files differ in which colour the goal wears, not in where the goal is.
    np.testing.assert_allclose(_centroid(first, clip.goal_color), _centroid(first_twin, twin.goal_color), atol=1.0)
    np.testing.assert_allclose(_centroid(first, clip.distraction_color),
                               _centroid(first_twin, twin.distraction_color), atol=1.0)
    assert np.linalg.norm(_centroid(first, clip.goal_color) - _centroid(first, clip.distraction_color)) > 5


def test_every_motion_has_one_rendering_per_assignment_with_the_colours_exchanged(built):
    engine, *_ = built
    by_motion: dict[str, list] = {}
    for clip in _clips(engine):
        by_motion.setdefault(clip.motion_id, []).append(clip)
    for pair in by_motion.values():
        assert sorted(c.color_assignment for c in pair) == [0, 1]
        first, second = pair
        assert first.id != second.id and first.filename != second.filename
        assert first.goal_color == second.distraction_color and first.goal_color != second.goal_color


def test_attention_check_goal_colour_differs_across_participants(built):
    engine, *_ = built
    clips = _clips(engine)
    attention = [c for c in clips if c.role == "attention"]
    assert sorted(c.color_assignment for c in attention) == [0, 1]
    assert {c.goal_color for c in attention} == set(OBJECT_PALETTE)
    # Participants alternate between the assignments (service.consent; which one starts is the
    # deployment secret's, tests/test_api_integrity.py): half of them see each attention goal colour.
    seen = []
    for sequence in range(40):
        mine = catalogue.clips_in_assignment(clips, sequence % 2)
        assert len(mine) == len(clips) // 2 and len({c.motion_id for c in mine}) == len(mine)
        seen.append(next(c.goal_color for c in mine if c.role == "attention"))
    assert seen.count("blue") == seen.count("orange") == 20


def test_report_lists_visibility_and_the_scene_gap_of_every_clip(built):
    _, study, _, report = built
    for check in report.checks:
        assert check.passed and set(check.visible_fraction) == {"goal", "distraction"}
        assert min(check.visible_fraction.values()) >= study.checks.min_visible_fraction
        assert 0 < check.checked_until <= study.clip_seconds
        if check.label.startswith("main"):
            # The real expert against the straight reach on the clip's scene, whatever planner filmed it.
            assert check.legibility_gap >= study.checks.min_legibility_gap
        else:
            assert check.legibility_gap is None
    assert "visible until" in report.checks[0].line() and "ok" in report.checks[0].line()


def test_second_build_reuses_and_force_rebuilds(built, tmp_path):
    engine, study, root, report = built
    again = build_catalogue(engine, study, root / "clips", planners=straight_planners(1.0), color_secret=SECRET,
                            shipped_dir=None)
    assert again.built == [] and sorted(again.reused) == sorted(report.built)
    # Forcing on a one-motion study (rendering the whole fixture twice is slow on a busy machine).
    engine = make_engine(f"sqlite:///{tmp_path / 'study.db'}")
    root = tmp_path
    study = fast_study(planners=("expert",), viewpoints=("side",), scenarios=study.scenarios[:1], practice=None,
                       attention=None)
    report = build_catalogue(engine, study, root / "clips", planners=straight_planners(1.0), color_secret=SECRET,
                             workers=1, shipped_dir=None)
    forced = build_catalogue(engine, study, root / "clips", planners=straight_planners(1.0), color_secret=SECRET,
                             force=True, workers=1, shipped_dir=None)
    assert forced.reused == [] and len(forced.built) == len(report.built)
    assert not set(forced.built) & set(report.built)
    active, inactive = _clips(engine), _clips(engine, active=False)
    assert sorted(c.id for c in active) == sorted(forced.built)
    assert sorted(c.id for c in inactive) == sorted(report.built)  # kept for old trials, no longer handed out
    assert all((root / "clips" / c.filename).exists() for c in active)


def test_missing_planner_is_named_with_the_command_that_produces_it(tmp_path, monkeypatch):
    import planners.base

    real = planners.base.make_planner

    def make(name, **kwargs):
        if name == "sac":
            raise FileNotFoundError("data/policies/sac.zip does not exist")
        return real(name, **kwargs) if name in ("expert", "straight") else straight_planners(1.0)[name]

    monkeypatch.setattr(planners.base, "make_planner", make)
    engine = make_engine(f"sqlite:///{tmp_path / 'study.db'}")
    study = fast_study(planners=("bc", "sac"), viewpoints=("side",), scenarios=fast_study().scenarios[:2],
                       practice=None, attention=None)
    seen = []
    report = build_catalogue(engine, study, tmp_path / "clips", on_missing=seen.append, workers=1, shipped_dir=None)
    assert list(report.missing) == ["sac"] and len(report.built) == 2 * 2  # bc/side on 2 variants, 2 colourings
    assert "legible train sac" in report.missing["sac"] and "sac.zip" in report.missing["sac"]
    assert seen[0].planner == "sac" and "legible train sac" in seen[0].hint
    assert planner_loading.missing_planners(study) == {"sac": report.missing["sac"]}
    for name in ("expert", "bc", "rlmix"):
        assert "legible " in planner_loading.planner_hint(name)
    # Each SAC planner names its own run's training command (one place: its class's train_hint).
    assert "--legibility-weight 4" in planner_loading.planner_hint("sac-legible")
    assert "--continuous-views" in planner_loading.planner_hint("sac-continuous")


# The previous default study's scene: the near object lies on the base-to-goal line, so the
# forearm covers it in the top view; swapped, start, goal and distraction line up from the top.
ON_THE_WAY = ScenarioSpec((0.6, 0.06, 0.01), (0.4, 0.02, 0.01), name="on-the-way")


@pytest.mark.parametrize("scene, failure", [(ON_THE_WAY, "hidden at"),
                                            (replace(ON_THE_WAY, swap=True), "cannot tell a legible motion")])
def test_weak_clips_are_refused_unless_allowed(tmp_path, scene, failure):
    engine = make_engine(f"sqlite:///{tmp_path / 'study.db'}")
    study = fast_study(planners=("straight",), viewpoints=("top",), scenarios=(scene,), practice=None, attention=None)
    report = build_catalogue(engine, study, tmp_path / "clips", workers=1, shipped_dir=None)
    assert report.built == [] and report.refused == report.weak == ["main straight/top on on-the-way"]
    assert any(failure in text for text in report.checks[0].failures) and not report.checks[0].passed
    assert not list((tmp_path / "clips").glob("*.mp4")), "a refused clip leaves no file behind"
    kept = build_catalogue(engine, study, tmp_path / "clips", workers=1, shipped_dir=None, allow_weak=True)
    assert len(kept.built) == 2 and kept.weak and not kept.refused


def _one_planner_per_motion_code() -> tuple[str, ...]:
    """The shipped planners with motion code of their own: the variants in planners.sac_variants
    run sac's or rlmix's code with another policy (test_planner_limits plans every one of them),
    so rendering each would only make this test grow with the registry."""
    return tuple(n for n in known_planners()
                 if n != "straight" and planner_class(n).__module__ != "planners.sac_variants")


def test_clips_of_every_planner_have_the_same_length(tmp_path):
    """The shipped planners themselves (BC stops on success, SAC arrives in 0.4 s): every clip
    lasts the study's clip length."""
    names = _one_planner_per_motion_code()
    assert set(names) == {"expert", "bc", "sac", "rlmix"}
    engine = make_engine(f"sqlite:///{tmp_path / 'study.db'}")
    study = fast_study(planners=names, viewpoints=("top",), scenarios=fast_study().scenarios[:1], practice=None,
                       attention=None)
    report = build_catalogue(engine, study, tmp_path / "clips", workers=1, shipped_dir=None, allow_weak=True)
    assert not report.missing
    clips = _clips(engine)
    assert sorted({c.planner for c in clips}) == sorted(names) and len(clips) == 2 * len(names)
    for clip in clips:
        assert clip.duration == pytest.approx(study.clip_seconds)
        assert probe_clip(tmp_path / "clips" / clip.filename)["duration"] == pytest.approx(study.clip_seconds)
