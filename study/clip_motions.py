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

``build_catalogue_with_motions`` is ``study.catalogue.build_catalogue`` plus this store. It hands
the catalogue planners that remember what they planned (``RecordingPlanners``), so each rendered
clip's motion is the very plan that was rendered, put on the study's timing by the same
deterministic function the catalogue used. A motion copied from the shipped clips takes the
trajectory shipped with it (``study.shipped_clips`` ships them); a shipped set from before
trajectories were shipped gets the motion planned again, which gives the same trajectory because
the shipped fingerprint guarantees the same planners, artefacts and code. A clip reused from an
earlier build that stored no trajectory is reported: ``legible clips build --force`` renders it
again with its motion.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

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
    return motions_dir(clips_dir) / f"{motion_key(clip)}.npz"


def _owner_only(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    os.chmod(folder, 0o700)


def store_motion(clips_dir: str | Path, clip: Clip, trajectory: Trajectory) -> Path:
    """Write the clip's motion (owner-only, like the clips)."""
    folder = motions_dir(clips_dir)
    _owner_only(folder)
    path = trajectory.save(motion_path(clips_dir, clip))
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


# ---------------------------------------------------------------------- recording what is planned
def scenario_key(scenario) -> str:
    """A scenario as the catalogue writes it in ``Clip.scenario_json``."""
    return json.dumps(scenario.to_dict(), sort_keys=True)


class RecordingPlanner:
    """A planner that remembers every plan it returns, by scenario (the catalogue's planners)."""

    def __init__(self, name: str, planner: Any, recorded: dict[tuple[str, str], Trajectory]):
        self.name, self.planner, self.recorded = name, planner, recorded

    def __getattr__(self, attribute: str) -> Any:
        if attribute == "planner":  # not yet set (copying, unpickling): never recurse
            raise AttributeError(attribute)
        return getattr(self.planner, attribute)

    def plan(self, scenario, *args, **kwargs) -> Trajectory:
        trajectory = self.planner.plan(scenario, *args, **kwargs)
        self.recorded[(self.name, scenario_key(scenario))] = trajectory
        return trajectory


class RecordingPlanners(Mapping):
    """Planner overrides for ``build_catalogue`` that record what they plan. A planner is loaded
    when the catalogue first asks for it (the given override, else the shipped planner), so a
    build that renders nothing loads nothing."""

    def __init__(self, names: tuple[str, ...] | list[str], overrides: Mapping | None = None,
                 definition: StudyDefinition | None = None):
        self.names = tuple(dict.fromkeys(names))
        self.overrides = overrides
        self.definition = definition  # its planner_options build the planners
        self.recorded: dict[tuple[str, str], Trajectory] = {}
        self._loaded: dict[str, RecordingPlanner] = {}

    def __getitem__(self, name: str) -> RecordingPlanner:
        if name not in self.names:
            raise KeyError(name)
        if name not in self._loaded:
            from study.planner_loading import load_planner  # PlannerUnavailable when it does not load

            options = self.definition.options_for(name) if self.definition else None
            self._loaded[name] = RecordingPlanner(name, load_planner(name, dict(self.overrides or {}), options),
                                                  self.recorded)
        return self._loaded[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)


# ---------------------------------------------------------------------- building
@dataclass
class MotionReport:
    stored: int = 0  # motions stored from this build's plans
    shipped: int = 0  # copied from the shipped clips' trajectories
    planned_again: int = 0  # shipped clips without a shipped trajectory: planned again
    kept: int = 0  # already stored
    missing: list[str] = field(default_factory=list)  # labels of clips with no motion (rebuild with --force)


def build_catalogue_with_motions(engine: Engine, definition: StudyDefinition, clips_dir: str | Path,
                                 planners: Mapping | None = None, *,
                                 shipped_dir: Path | None = SHIPPED_CLIPS_DIR,
                                 **options: Any) -> tuple[CatalogueReport, MotionReport]:
    """``build_catalogue`` (same options), then the motion of every active clip of the study
    stored beside it (see the module doc)."""
    from study.catalogue import build_catalogue
    from study.clip_specs import clip_specs

    names = [spec.planner for spec in clip_specs(definition)]
    recorder = RecordingPlanners(names, planners, definition)
    # build_catalogue reads its overrides with `in`, `[]` and truthiness only: a Mapping serves.
    report = build_catalogue(engine, definition, clips_dir, planners=cast(dict, recorder), shipped_dir=shipped_dir,
                             **options)
    motions = store_motions(engine, definition, clips_dir, recorder, report, shipped_dir)
    return report, motions


def store_motions(engine: Engine, definition: StudyDefinition, clips_dir: str | Path, recorder: RecordingPlanners,
                  report: CatalogueReport, shipped_dir: Path | None) -> MotionReport:
    from sqlmodel import Session, select

    from study.catalogue import ensure_study
    from study.clip_pipeline import study_timed
    from study.clip_specs import clip_key, clip_specs
    from study.models import Clip

    out = MotionReport()
    specs = {spec.key: spec for spec in clip_specs(definition)}
    shipped_ids = set(report.shipped)
    manifest: dict[str, Any] = {}
    fingerprints = None
    if shipped_ids and shipped_dir is not None:
        from study.shipped_clips import Fingerprints, load_manifest

        manifest, fingerprints = load_manifest(Path(shipped_dir) / definition.slug), Fingerprints(definition)
    with Session(engine) as session:
        study = ensure_study(session, definition)
        clips = list(session.exec(select(Clip).where(Clip.study_id == study.id, Clip.active == True)))  # noqa: E712
    done: set[str] = set()
    for clip in clips:
        if motion_key(clip) in done:
            continue
        done.add(motion_key(clip))
        spec = specs.get(clip_key(clip))
        label = spec.label if spec else f"{clip.role} {clip.planner}/{clip.viewpoint}"
        if motion_path(clips_dir, clip).exists():
            out.kept += 1
            continue
        recorded = recorder.recorded.get((clip.planner, clip.scenario_json))
        if recorded is not None:
            store_motion(clips_dir, clip, study_timed(recorded, definition))
            out.stored += 1
            continue
        if clip.id not in shipped_ids or spec is None:
            out.missing.append(label)
            continue
        entry = manifest.get(fingerprints(spec)) if fingerprints else None
        name = (entry or {}).get("trajectory")
        source = Path(shipped_dir) / definition.slug / name if name and shipped_dir is not None else None
        if source is not None and source.exists():
            store_motion(clips_dir, clip, Trajectory.load(source))
            out.shipped += 1
            continue
        from robot.scenario import Scenario

        planned = recorder[clip.planner].plan(Scenario.from_dict(json.loads(clip.scenario_json)))
        timed = study_timed(planned, definition)
        timed.metadata = {**timed.metadata, "planned_again": "shipped clip without a shipped trajectory; the "
                          "fingerprint guarantees the same planners, artefacts and code"}
        store_motion(clips_dir, clip, timed)
        out.planned_again += 1
    return out


def copy_motion(clips_dir: str | Path, clip: Clip, target: Path) -> Path:
    """Copy the clip's stored motion to ``target`` (.npz, with its .json sidecar)."""
    source = motion_path(clips_dir, clip)
    target = Path(target).with_suffix(".npz")
    shutil.copyfile(source, target)
    shutil.copyfile(source.with_suffix(".json"), target.with_suffix(".json"))
    return target
