"""Shipped clips: a fresh clone copies them instead of rendering, a retrained planner or changed
code renders its clips again, and the committed clips match the default study as it is now."""

import json
from pathlib import Path

import pytest
from sqlmodel import Session, select
from study_helpers import fast_study

from planners import registry
from planners.demos import DEFAULT_DEMOS_DIR
from planners.sac import DEFAULT_POLICY, RUN_CONFIG
from planners.sac_variants import RLMixLegiblePlanner, SACLegiblePlanner
from planners.straight import StraightPlanner
from study import clip_rendering, shipped_clips
from study.catalogue import build_catalogue
from study.clip_pipeline import assignment_colors
from study.clip_specs import clip_specs
from study.db import make_engine
from study.definition import load_study
from study.models import Clip
from study.shipped_clips import (
    MANIFEST,
    RENDER_SOURCES,
    REPO_ROOT,
    SHIPPED_CLIPS_DIR,
    Fingerprints,
    artefact_fingerprint,
    code_fingerprint,
    load_manifest,
    ship,
)


class Unplannable:
    """Stands in for a planner that must not be asked: shipped motions are copied, not planned."""

    name = "straight"

    def plan(self, scenario):
        raise AssertionError("a shipped motion was planned again")


@pytest.fixture()
def tiny(tmp_path, monkeypatch):
    artefact = tmp_path / "policy.bin"
    artefact.write_bytes(b"trained weights, version 1")
    # Give the straight planner an artefact, as a trained planner has one.
    monkeypatch.setattr(StraightPlanner, "artefacts", classmethod(lambda cls: (artefact,)))
    study = fast_study(slug="tiny", planners=("straight",), viewpoints=("side",), scenarios=load_study().scenarios[:1],
                       practice=None, attention=None)
    out = ship(study, tmp_path / "shipped", workers=1)
    return study, out, artefact, tmp_path


def test_a_fresh_build_copies_the_shipped_clips_under_new_ids(tiny):
    study, out, _, tmp_path = tiny
    manifest = json.loads((out / MANIFEST).read_text())
    (entry,) = manifest["motions"].values()
    assert sorted(entry["files"]) == ["goal_blue", "goal_orange"] and entry["check"]["failures"] == []
    engine = make_engine(f"sqlite:///{tmp_path / 'fresh.db'}")
    report = build_catalogue(engine, study, tmp_path / "clips", planners={"straight": Unplannable()},
                             color_secret="deployment", shipped_dir=tmp_path / "shipped", workers=1)
    assert len(report.shipped) == 2 and sorted(report.built) == sorted(report.shipped) and not report.refused
    with Session(engine) as session:
        clips = list(session.exec(select(Clip)))
    (spec,) = clip_specs(study)
    for clip in clips:
        # Fresh opaque ids: the served name never matches a public shipped file's.
        assert clip.filename not in entry["files"].values()
        assert clip.goal_color == assignment_colors(b"deployment", spec.motion_key, clip.color_assignment)["goal"]
        shipped_file = out / entry["files"][f"goal_{clip.goal_color}"]
        assert (tmp_path / "clips" / clip.filename).read_bytes() == shipped_file.read_bytes()
        assert clip.duration == pytest.approx(study.clip_seconds)


def _fresh_build(study, tmp_path, name: str, planner=None):
    """A deployment's first build (in ``tmp_path / name``) beside the tiny study's shipped clips."""
    engine = make_engine(f"sqlite:///{tmp_path / name}.db")
    report = build_catalogue(engine, study, tmp_path / name, planners=None if planner is None else {"straight": planner},
                             color_secret="deployment", shipped_dir=tmp_path / "shipped", workers=1)
    engine.dispose()
    return report


def test_a_retrained_planner_renders_the_motions_it_changed_again(tiny):
    study, _, artefact, tmp_path = tiny
    artefact.write_bytes(b"trained weights, version 2")
    report = _fresh_build(study, tmp_path, "nudged", Nudged())
    assert report.shipped == [] and len(report.built) == 2
    # Retrained, yet planning the very motion it shipped: its clips are copied.
    assert len(_fresh_build(study, tmp_path, "same").shipped) == 2


def test_the_fingerprint_follows_the_artefacts_each_planner_loads(tmp_path, monkeypatch):
    """The artefacts come from the planner classes: every registered planner's default files,
    the sac-legible policy included (its clips go stale when it is retrained)."""
    assert registry.artefacts("sac") == registry.artefacts("rlmix") == (DEFAULT_POLICY, DEFAULT_POLICY.parent / RUN_CONFIG)
    assert registry.artefacts("expert") == (DEFAULT_DEMOS_DIR,) and registry.artefacts("straight") == ()
    run = tmp_path / "sac-legible" / "seed0"
    run.mkdir(parents=True)
    (run / "policy.zip").write_bytes(b"trained weights, version 1")
    (run / RUN_CONFIG).write_text("{}")
    for planner in (SACLegiblePlanner, RLMixLegiblePlanner):
        monkeypatch.setattr(planner, "default_policy", run / "policy.zip")
    before = {name: artefact_fingerprint(name) for name in ("sac-legible", "rlmix-legible")}
    assert before["sac-legible"] == before["rlmix-legible"] != artefact_fingerprint("straight")
    (run / "policy.zip").write_bytes(b"trained weights, version 2")
    assert all(artefact_fingerprint(name) != fingerprint for name, fingerprint in before.items())
    (run / RUN_CONFIG).write_text('{"env": {"version": "v1"}}')  # the dynamics it runs on count too
    assert artefact_fingerprint("sac-legible") not in set(before.values())


def test_the_code_fingerprint_covers_the_robot_and_planner_sources(tmp_path):
    (tmp_path / "robot").mkdir()
    (tmp_path / "robot" / "render.py").write_text("FPS = 30\n")
    before = code_fingerprint(tmp_path)
    (tmp_path / "robot" / "render.py").write_text("FPS = 25\n")
    assert code_fingerprint(tmp_path) != before


def test_the_shipped_clips_match_the_default_study_as_it_is():
    """Fails when a planner's artefacts, the renderer or the study changed since the clips were
    shipped: run `python -m study.shipped_clips` and commit data/shipped_clips/."""
    study = load_study()
    manifest = load_manifest(SHIPPED_CLIPS_DIR / study.slug)
    fingerprints = Fingerprints(study)
    stale = [spec.label for spec in clip_specs(study) if fingerprints(spec) not in manifest]
    assert not stale, (f"{len(stale)} of the default study's shipped motions are stale or missing (e.g. {stale[:3]}); "
                       "regenerate them: python -m study.shipped_clips")
    size = sum(p.stat().st_size for p in (SHIPPED_CLIPS_DIR / study.slug).iterdir())
    assert size < 8e6, f"shipped clips take {size / 1e6:.1f} MB; keep them to a few MB"


def test_shipped_motions_travel_with_their_clips(tiny):
    """A shipped motion carries the trajectory it was rendered from; a fresh build stores it with
    the copied clips (nothing is planned); a shipped set from before trajectories were shipped gets
    its motion planned again, the same one."""
    import numpy as np

    from planners.base import make_planner
    from robot.scenario import Scenario
    from robot.trajectory import Trajectory
    from study.clip_motions import build_catalogue_with_motions, load_motion
    from study.clip_pipeline import study_timed

    study, out, _, tmp_path = tiny
    manifest = json.loads((out / MANIFEST).read_text())
    (entry,) = manifest["motions"].values()
    shipped = Trajectory.load(out / entry["trajectory"])
    (spec,) = clip_specs(study)
    expected = study_timed(make_planner("straight").plan(Scenario.from_dict(json.loads(spec.scenario_json))), study)
    np.testing.assert_allclose(shipped.tip_positions, expected.tip_positions)
    engine = make_engine(f"sqlite:///{tmp_path / 'fresh.db'}")
    report, motions = build_catalogue_with_motions(engine, study, tmp_path / "clips", planners={"straight": Unplannable()},
                                                   shipped_dir=tmp_path / "shipped", workers=1)
    assert len(report.shipped) == 2 and (motions.shipped, motions.stored, motions.missing) == (1, 0, [])
    with Session(engine) as session:
        clips = list(session.exec(select(Clip)))
    for clip in clips:
        np.testing.assert_array_equal(load_motion(tmp_path / "clips", clip).tip_positions, shipped.tip_positions)
    engine.dispose()

    # An older shipped set: no trajectory in its manifest.
    del entry["trajectory"]
    (out / MANIFEST).write_text(json.dumps(manifest))
    engine = make_engine(f"sqlite:///{tmp_path / 'older.db'}")
    report, motions = build_catalogue_with_motions(engine, study, tmp_path / "older-clips",
                                                   shipped_dir=tmp_path / "shipped", workers=1)
    assert len(report.shipped) == 2 and motions.planned_again == 1 and motions.missing == []
    with Session(engine) as session:
        clip = session.exec(select(Clip)).first()
    again = load_motion(tmp_path / "older-clips", clip)
    np.testing.assert_allclose(again.tip_positions, shipped.tip_positions)
    assert "planned_again" in again.metadata
    engine.dispose()


class Nudged:
    """The straight reach with every joint ``offset`` radians off: a micro-radian makes another
    motion, however close; 1e-13 is rounding (a policy's motion planned in another process)."""

    name = "straight"

    def __init__(self, offset: float = 1e-6):
        self.offset = offset

    def plan(self, scenario):
        from planners.base import make_planner

        trajectory = make_planner("straight").plan(scenario)
        trajectory.joints = trajectory.joints + self.offset
        return trajectory


def _no_rendering(jobs, workers, on_done):
    """Stands in for the render pool where nothing may be rendered (the jobs are still drawn,
    so every motion is planned and offered for reuse)."""
    assert list(jobs) == [], "a motion was rendered again"


def _edited_code(monkeypatch, renderer: bool = False):
    """As if a file under robot/ or planners/ had been edited (and, with ``renderer``, one the
    renderer is made of)."""
    monkeypatch.setattr(shipped_clips, "code_fingerprint", lambda root=REPO_ROOT: "planners/compare.py edited")
    if renderer:
        monkeypatch.setattr(shipped_clips, "render_fingerprint", lambda root=REPO_ROOT: "robot/render.py edited")


def test_changed_code_that_plans_the_same_motion_copies_the_shipped_clips(tiny, monkeypatch):
    study, out, _, tmp_path = tiny
    (spec,) = clip_specs(study)
    (entry,) = json.loads((out / MANIFEST).read_text())["motions"].values()
    assert entry["render_key"] == Fingerprints(study).render_key(spec)
    _edited_code(monkeypatch)
    assert Fingerprints(study)(spec) not in load_manifest(out)  # stale by its fingerprint
    monkeypatch.setattr(clip_rendering, "render_all", _no_rendering)
    engine = make_engine(f"sqlite:///{tmp_path / 'fresh.db'}")
    report = build_catalogue(engine, study, tmp_path / "clips", color_secret="deployment",
                             shipped_dir=tmp_path / "shipped", workers=1)
    assert len(report.shipped) == 2 and sorted(report.built) == sorted(report.shipped) and not report.refused
    (check,) = report.checks
    assert check.passed and check.legibility_gap == pytest.approx(entry["check"]["legibility_gap"])
    assert check.visible_fraction == entry["check"]["visible_fraction"]
    with Session(engine) as session:
        clips = list(session.exec(select(Clip)))
    for clip in clips:
        assert (tmp_path / "clips" / clip.filename).read_bytes() == (out / entry["files"][f"goal_{clip.goal_color}"]).read_bytes()
    engine.dispose()


def test_a_motion_that_changed_or_a_changed_renderer_renders_again(tiny, monkeypatch):
    study, _, _, tmp_path = tiny
    _edited_code(monkeypatch)
    report = _fresh_build(study, tmp_path, "nudged", Nudged())
    assert report.shipped == [] and len(report.built) == 2
    assert len(_fresh_build(study, tmp_path, "rounded", Nudged(1e-13)).shipped) == 2
    _edited_code(monkeypatch, renderer=True)
    report = _fresh_build(study, tmp_path, "renderer")
    assert report.shipped == [] and len(report.built) == 2


def test_shipping_again_after_an_edit_that_moves_nothing_renders_nothing(tiny, monkeypatch):
    import hashlib

    study, out, _, tmp_path = tiny
    before = json.loads((out / MANIFEST).read_text())["motions"]
    digests = sorted(hashlib.sha256(p.read_bytes()).hexdigest() for p in out.glob("*.mp4"))
    _edited_code(monkeypatch)
    monkeypatch.setattr(clip_rendering, "render_all", _no_rendering)
    ship(study, tmp_path / "shipped", workers=1)
    after = json.loads((out / MANIFEST).read_text())["motions"]
    (spec,) = clip_specs(study)
    assert list(after) == [Fingerprints(study)(spec)] and list(after) != list(before)
    assert sorted(hashlib.sha256(p.read_bytes()).hexdigest() for p in out.glob("*.mp4")) == digests
    with pytest.raises(AssertionError, match="rendered again"):  # and --fresh renders it all
        ship(study, tmp_path / "shipped", workers=1, fresh=True)


def test_the_renderer_is_made_of_the_render_sources_alone():
    """RENDER_SOURCES must name every project module the renderer imports, or an edit to one
    would leave reused clips that no longer match what rendering would make."""
    import ast

    names = {Path(entry).with_suffix("").as_posix().replace("/", ".") for entry in RENDER_SOURCES}
    seen, todo = set(), ["robot.render_pool"]
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        seen.add(module)
        tree = ast.parse((REPO_ROOT / (module.replace(".", "/") + ".py")).read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in ("robot", "study"):
                todo.append(node.module)
            elif isinstance(node, ast.Import):
                todo += [alias.name for alias in node.names if alias.name.split(".")[0] in ("robot", "study")]
    assert seen <= names, f"the renderer imports {sorted(seen - names)}, which RENDER_SOURCES leaves out"
    assert all((REPO_ROOT / entry).exists() for entry in RENDER_SOURCES)
