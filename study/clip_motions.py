"""The motion behind each clip, kept with the clip on the server, for model participants.

A model participant (``study.model_observer``) watches the motion a clip shows, so it needs the
trajectory that made the clip. The catalogue renders every motion from a trajectory
(``study.clip_pipeline.study_timed`` of the planner's plan); this module keeps that trajectory
beside the clip files, ``CLIPS_DIR/motions/<motion id>.npz`` + ``.json`` (the Trajectory
contract, ``robot.trajectory``), one per motion (both colour renderings of a motion share it).
The folder is the owner's only, like the clips. Nothing in the participant API reaches it: the
participant routes serve a clip's video by the file name stored in its database row and know
nothing of this folder. Researchers fetch a motion by clip id with the token
(``GET /api/researcher/clips/{clip_id}/motion``, ``app.api.routers.motions``), which is what
``legible study simulate`` does, so the simulator needs no planners and no checkout of its own.

The catalogue stores each motion as it registers the motion's clips
(``study.catalogue_writer.CatalogueWriter.register``): a rendered motion with the very trajectory
that was rendered (the plan on the study's timing), a motion copied from the shipped clips with
the trajectory shipped with it (``study.shipped_clips`` ships them). ``build_catalogue_with_motions``
is ``study.catalogue.build_catalogue`` plus what such a build cannot store: a shipped set from
before trajectories were shipped gets the motion planned again, which gives the same trajectory
because the shipped fingerprint guarantees the same planners, artefacts and code. A clip reused
from an earlier build that stored no trajectory is reported: ``legible clips build --force``
renders it again with its motion.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from robot.trajectory import Trajectory
from study.definition import StudyDefinition
from study.shipped_clips import SHIPPED_CLIPS_DIR

if TYPE_CHECKING:
    from sqlalchemy.engine import Engine

    from study.catalogue_writer import CatalogueReport
    from study.models import Clip

MOTIONS_SUBDIR = "motions"


# ---------------------------------------------------------------------- the store
def motions_dir(clips_dir: str | Path) -> Path:
    return Path(clips_dir) / MOTIONS_SUBDIR


def motion_key(clip: Clip) -> str:
    """The stored motion's name: the clip's motion id (rows from before motion ids: its own id)."""
    return clip.motion_id or clip.id


def motion_path(clips_dir: str | Path, clip: Clip) -> Path:
    return _motion_file(clips_dir, motion_key(clip))


def _motion_file(clips_dir: str | Path, key: str) -> Path:
    return motions_dir(clips_dir) / f"{key}.npz"


def _owner_only(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    os.chmod(folder, 0o700)


def store_motion(clips_dir: str | Path, key: str, trajectory: Trajectory) -> Path:
    """Write the motion called ``key`` (its clips' motion id; owner-only, like the clips)."""
    folder = motions_dir(clips_dir)
    _owner_only(folder)
    path = trajectory.save(_motion_file(clips_dir, key))
    for written in (path, path.with_suffix(".json")):
        os.chmod(written, 0o600)
    return path


def load_motion(clips_dir: str | Path, clip: Clip) -> Trajectory | None:
    """The trajectory that made ``clip`` (None when none is stored)."""
    path = motion_path(clips_dir, clip)
    return Trajectory.load(path) if path.exists() and path.with_suffix(".json").exists() else None


def trajectory_to_json(trajectory: Trajectory) -> dict[str, Any]:
    """The Trajectory contract as JSON (arrays as lists), for the researcher API."""
    return {"times": trajectory.times.tolist(), "joints": trajectory.joints.tolist(),
            "tip_positions": trajectory.tip_positions.tolist(),
            "tip_orientations": trajectory.tip_orientations.tolist(),
            "scenario": trajectory.scenario.to_dict(), "planner": trajectory.planner,
            "success": bool(trajectory.success), "duration": trajectory.duration,
            "metadata": json.loads(json.dumps(trajectory.metadata, default=str))}


def trajectory_from_json(data: dict[str, Any]) -> Trajectory:
    """Inverse of ``trajectory_to_json``."""
    from robot.scenario import Scenario

    return Trajectory(data["times"], data["joints"], data["tip_positions"], data["tip_orientations"],
                      Scenario.from_dict(data["scenario"]), data["planner"], bool(data["success"]),
                      data.get("metadata") or {})


# ---------------------------------------------------------------------- building
@dataclass
class MotionReport:
    stored: int = 0  # motions stored from this build's plans
    shipped: int = 0  # copied from the shipped clips' trajectories
    planned_again: int = 0  # shipped clips without a shipped trajectory: planned again
    kept: int = 0  # already stored
    missing: list[str] = field(default_factory=list)  # labels of clips with no motion (rebuild with --force)


def build_catalogue_with_motions(engine: Engine, definition: StudyDefinition, clips_dir: str | Path,
                                 planners: dict[str, Any] | None = None, *,
                                 shipped_dir: Path | None = SHIPPED_CLIPS_DIR,
                                 **options: Any) -> tuple[CatalogueReport, MotionReport]:
    """``build_catalogue`` (same options), which stores the motion of every clip it adds, then
    the motions it could not store (see the module doc) and a count of them all."""
    from study.catalogue import build_catalogue

    report = build_catalogue(engine, definition, clips_dir, planners=planners, shipped_dir=shipped_dir, **options)
    return report, store_missing_motions(engine, definition, clips_dir, report, planners)


def store_missing_motions(engine: Engine, definition: StudyDefinition, clips_dir: str | Path,
                          report: CatalogueReport, planners: dict[str, Any] | None = None) -> MotionReport:
    """Count the motions of the study's active clips by where they came from; plan again those
    of clips shipped without a trajectory (``planners``: as ``build_catalogue``'s), and list the
    clips that still have none."""
    from sqlmodel import Session, select

    from robot.scenario import Scenario
    from study.catalogue import ensure_study
    from study.clip_pipeline import study_timed
    from study.clip_specs import clip_key, clip_specs
    from study.models import Clip
    from study.planner_loading import load_planner  # PlannerUnavailable when it does not load

    out = MotionReport()
    labels = {spec.key: spec.label for spec in clip_specs(definition)}
    built, shipped = set(report.built), set(report.shipped)
    with Session(engine) as session:
        study = ensure_study(session, definition)
        clips = list(session.exec(select(Clip).where(Clip.study_id == study.id, Clip.active == True)))  # noqa: E712
    loaded: dict[str, Any] = {}
    done: set[str] = set()
    for clip in clips:
        if motion_key(clip) in done:
            continue
        done.add(motion_key(clip))
        if motion_path(clips_dir, clip).exists():
            if clip.id in shipped:
                out.shipped += 1
            elif clip.id in built:
                out.stored += 1
            else:
                out.kept += 1
            continue
        if clip.id not in shipped:
            out.missing.append(labels.get(clip_key(clip), f"{clip.role} {clip.planner}/{clip.viewpoint}"))
            continue
        if clip.planner not in loaded:
            loaded[clip.planner] = load_planner(clip.planner, planners, definition.options_for(clip.planner))
        planned = loaded[clip.planner].plan(Scenario.from_dict(json.loads(clip.scenario_json)))
        timed = study_timed(planned, definition)
        timed.metadata = {**timed.metadata, "planned_again": "shipped clip without a shipped trajectory; the "
                          "fingerprint guarantees the same planners, artefacts and code"}
        store_motion(clips_dir, motion_key(clip), timed)
        out.planned_again += 1
    return out


def copy_motion(clips_dir: str | Path, clip: Clip, target: Path) -> Path:
    """Copy the clip's stored motion to ``target`` (.npz, with its .json sidecar)."""
    source = motion_path(clips_dir, clip)
    target = Path(target).with_suffix(".npz")
    shutil.copyfile(source, target)
    shutil.copyfile(source.with_suffix(".json"), target.with_suffix(".json"))
    return target
