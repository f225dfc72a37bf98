"""The clip catalogue: every clip a study shows, rendered once and stored under opaque ids.

``build_catalogue`` keeps the clips already built for the same design, copies the motions
shipped with the code whose fingerprint matches (``study.shipped_clips.copy_shipped``) or whose
motion, planned again, is the shipped one (``study.shipped_clips.ShippedReuse``) and renders the
rest (``study.clip_rendering``): each motion planned with its planner, put on the
study's timing and clip length (``study.clip_pipeline``), rendered from its viewpoint in both
colour assignments (two files, ``CLIPS_DIR/<random id>.mp4``) and recorded with the truth
(planner, viewpoint, scenario, which colour is the goal, timing, duration) in the database, one
row per file (``study.catalogue_writer``). Before a motion is catalogued it is checked: both
objects visible until the arm arrives, and a scene on which the expert is clearly more legible
than the straight reach; a motion that fails is refused (kept, with a warning, with
``allow_weak``). A planner that does not load is reported with the command that produces it
(``study.planner_loading``), and the other conditions are still built.

The two renderings of a motion share ``Clip.motion_id`` and differ in ``Clip.color_assignment``,
file and colours; at consent the service gives each participant the rows of one assignment
(``clips_in_assignment``).
"""

from __future__ import annotations

import json
import logging
import secrets
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sqlalchemy.engine import Engine
from sqlmodel import Session, select

from robot.paths import runtime_dir
from study.clip_specs import ClipSpec, clip_key, clip_specs
from study.definition import StudyDefinition
from study.models import Clip, Study
from study.planner_loading import PlannerUnavailable
from study.shipped_clips import SHIPPED_CLIPS_DIR

if TYPE_CHECKING:
    from study.catalogue_writer import CatalogueReport

log = logging.getLogger("legible.clips")

DEFAULT_CLIPS_DIR = runtime_dir() / "clips"


def ensure_study(session: Session, definition: StudyDefinition) -> Study:
    """The study's row, created or brought up to date with the definition."""
    study = session.exec(select(Study).where(Study.slug == definition.slug)).first()
    text = json.dumps(definition.to_dict(), sort_keys=True)
    if study is None:
        study = Study(slug=definition.slug, title=definition.title, definition_json=text)
        session.add(study)
    elif study.definition_json != text:
        study.definition_json, study.title = text, definition.title
        session.add(study)
    session.commit()
    session.refresh(study)
    return study


def _matches(clip: Clip, spec: ClipSpec, definition: StudyDefinition) -> bool:
    from study.catalogue_writer import MEDIA_TYPES

    r = definition.render
    return clip_key(clip) == spec.key and (
        clip.width, clip.height, clip.fps, clip.media_type, clip.timing) == (
        r.width, r.height, r.fps, MEDIA_TYPES[r.format], definition.timing) and abs(
        clip.duration - definition.clip_seconds) < 0.5 / r.fps


def _keep_built(session: Session, study_id: int, definition: StudyDefinition, clips_dir: Path, force: bool,
                report: CatalogueReport) -> list[ClipSpec]:
    """Keep the study's clips that still match its design (both renderings of a motion, files
    present; none with ``force``), retire the others; returns the specs still to build."""
    from study import clip_pipeline as pipeline

    existing = list(session.exec(select(Clip).where(Clip.study_id == study_id, Clip.active == True)))  # noqa: E712
    pairs: dict[str, list[Clip]] = {}
    for clip in existing:
        pairs.setdefault(clip.motion_id or clip.id, []).append(clip)
    todo: list[ClipSpec] = []
    keep: set[str] = set()
    for spec in clip_specs(definition):
        match = None if force else next(
            (pair for motion, pair in pairs.items() if motion not in keep
             and sorted(c.color_assignment for c in pair) == list(pipeline.COLOR_ASSIGNMENTS)
             and all(_matches(c, spec, definition) and (clips_dir / c.filename).exists() for c in pair)), None)
        if match is not None:
            keep.add(match[0].motion_id or match[0].id)
            report.reused += [c.id for c in match]
        else:
            todo.append(spec)
    # Clips that no longer belong to the design stay in the database (old trials point at
    # them) but are no longer handed to new participants.
    for clip in existing:
        if (clip.motion_id or clip.id) not in keep:
            clip.active = False
            session.add(clip)
    session.commit()
    return todo


def build_catalogue(engine: Engine, definition: StudyDefinition, clips_dir: str | Path = DEFAULT_CLIPS_DIR,
                    planners: dict[str, Any] | None = None, force: bool = False,
                    on_progress: Callable[[int, int, str], None] | None = None,
                    on_missing: Callable[[PlannerUnavailable], None] | None = None, *,
                    color_secret: str | bytes | None = None, allow_weak: bool = False, workers: int | None = None,
                    shipped_dir: Path | None = SHIPPED_CLIPS_DIR) -> CatalogueReport:
    """Render the study's clips that are not built yet (all of them with ``force``).

    ``planners`` maps planner names to planner objects to use instead of the shipped ones
    (tests map every name to the straight planner); the scene check always compares the real
    expert with the straight reach. ``color_secret`` is the deployment's secret that picks each
    motion's colours (the service keeps it beside the token; None: a fresh one for this build).
    ``workers`` render processes (default: one per core). ``shipped_dir``: where shipped clips
    are looked for (None, or ``force``: render everything). Each motion is committed as soon as
    it is rendered and checked, so an interrupted build resumes where it stopped.
    ``on_progress(done, total, line)`` gets one line per motion, also logged to the
    ``legible.clips`` logger.
    """
    from study.catalogue_writer import CatalogueReport, CatalogueWriter
    from study.clip_rendering import render_motions
    from study.shipped_clips import ShippedReuse, copy_shipped

    secret = secrets.token_bytes(32) if color_secret is None else (
        color_secret.encode() if isinstance(color_secret, str) else bytes(color_secret))
    clips_dir = Path(clips_dir)
    clips_dir.mkdir(parents=True, exist_ok=True)
    report = CatalogueReport()
    with Session(engine) as session:
        study_id = ensure_study(session, definition).id
        assert study_id is not None  # the commit in ensure_study assigned it
        todo = _keep_built(session, study_id, definition, clips_dir, force, report)

    writer = CatalogueWriter(engine, definition, study_id, clips_dir, secret, report, len(todo),
                             allow_weak=allow_weak, on_progress=on_progress)
    started = time.perf_counter()
    reuse = None
    if shipped_dir is not None and not force:
        todo = copy_shipped(writer, todo, Path(shipped_dir) / definition.slug)
        reuse = ShippedReuse(Path(shipped_dir) / definition.slug, definition)
    render_motions(writer, todo, planners, workers, on_missing, reuse=reuse)
    log.info("catalogue: %d clips rendered, %d shipped, %d reused in %.1f s", len(report.built) - len(report.shipped),
             len(report.shipped), len(report.reused), time.perf_counter() - started)
    return report


def clips_in_assignment(clips: list[Clip], assignment: int) -> list[Clip]:
    """The renderings of ``clips`` in one colour assignment: one clip per motion."""
    return [clip for clip in clips if clip.color_assignment == assignment]
