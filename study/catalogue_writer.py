"""One catalogue build's bookkeeping, shared by its two sources of clips (shipped copies,
``study.shipped_clips.copy_shipped``; fresh renderings, ``study.clip_rendering``): the clip rows
it adds with the motion each shows, each motion's check verdict, and a progress line per motion."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sqlalchemy.engine import Engine
from sqlmodel import Session

from robot.trajectory import Trajectory
from study import clip_pipeline as pipeline
from study.clip_specs import ClipSpec
from study.definition import StudyDefinition
from study.models import Clip, opaque_id

log = logging.getLogger("legible.clips")

MEDIA_TYPES = {"mp4": "video/mp4", "webm": "video/webm"}


@dataclass
class CatalogueReport:
    built: list[str] = field(default_factory=list)  # clip ids rendered now (two per motion)
    reused: list[str] = field(default_factory=list)  # clip ids kept from an earlier build
    shipped: list[str] = field(default_factory=list)  # clip ids copied from the shipped clips (also in built)
    missing: dict[str, str] = field(default_factory=dict)  # planner -> message with the fix
    checks: list[pipeline.ClipCheck] = field(default_factory=list)  # per motion checked in this build
    weak: list[str] = field(default_factory=list)  # labels of motions that failed a check
    refused: list[str] = field(default_factory=list)  # ... and were left out (no allow_weak)

    @property
    def total(self) -> int:
        return len(self.built) + len(self.reused)


class CatalogueWriter:
    """Adds one build's motions to the catalogue of study ``study_id``: ``total`` motions to
    go, files under ``clips_dir``, colours from the deployment's ``secret``."""

    def __init__(self, engine: Engine, definition: StudyDefinition, study_id: int, clips_dir: Path, secret: bytes,
                 report: CatalogueReport, total: int, *, allow_weak: bool = False,
                 on_progress: Callable[[int, int, str], None] | None = None):
        self.engine, self.definition, self.study_id = engine, definition, study_id
        self.clips_dir, self.secret, self.report = clips_dir, secret, report
        self.total, self.done = total, 0
        self.allow_weak, self.on_progress = allow_weak, on_progress

    def colors(self, spec: ClipSpec, assignment: int) -> dict[str, str]:
        """Goal and distraction colours of ``spec``'s motion in one colour assignment."""
        return pipeline.assignment_colors(self.secret, spec.motion_key, assignment)

    def new_file(self) -> tuple[str, Path]:
        """A fresh opaque clip id and the file its rendering goes to."""
        clip_id = opaque_id()
        return clip_id, self.clips_dir / f"{clip_id}.{self.definition.render.format}"

    def judge(self, spec: ClipSpec, check: pipeline.ClipCheck) -> bool:
        """Record the check; True if the motion goes into the catalogue."""
        self.report.checks.append(check)
        if check.passed:
            return True
        self.report.weak.append(spec.label)
        if self.allow_weak:
            log.warning("weak clip kept (--allow-weak): %s", check.line())
            return True
        self.report.refused.append(spec.label)
        return False

    def register(self, spec: ClipSpec, rows: list[dict[str, Any]], motion: Trajectory | None) -> None:
        """Commit the motion's clips (one row per colour assignment, sharing a motion id), so
        that an interrupted build resumes after it, with ``motion``, the trajectory they show,
        stored beside them first (``study.clip_motions``; None: a shipped clip without one)."""
        from study.clip_motions import store_motion

        motion_id = opaque_id()
        if motion is not None:  # before the rows: a row never points at a motion not yet written
            store_motion(self.clips_dir, motion_id, motion)
        with Session(self.engine) as session:
            for row in rows:
                session.add(Clip(study_id=self.study_id, role=spec.role, planner=spec.planner,
                                 viewpoint=spec.viewpoint, repetition=spec.repetition,
                                 scenario_index=spec.scenario_index, scenario_name=spec.scenario_name,
                                 scenario_json=spec.scenario_json,
                                 media_type=MEDIA_TYPES[self.definition.render.format], motion_id=motion_id,
                                 timing=self.definition.timing, planner_options=spec.planner_options, **row))
            session.commit()
        self.report.built += [row["id"] for row in rows]

    def finished(self, line: str) -> None:
        """One motion done (kept or not): its progress line, logged and passed on."""
        self.done += 1
        text = f"clip {self.done}/{self.total} {line}"
        log.info(text)
        if self.on_progress:
            self.on_progress(self.done, self.total, text)
