"""Clips shipped with the code, so that a fresh clone serves the default study at once.

``data/shipped_clips/<study slug>/`` holds the study's clips (H.264, yuv420p, faststart; both
colour assignments of every motion, named by goal colour), the trajectory each motion was
rendered from (``motion-<id>.npz`` + ``.json``, the Trajectory contract; model participants watch
it, ``study.clip_motions``) and ``manifest.json``, which maps each motion's *fingerprint* to its
files, its trajectory and its check results. The fingerprint covers everything
that made the pixels: the clip's design (planner, viewpoint, scene, take), the study's timing,
clip length and render settings, the source of ``robot/``, ``planners/`` and the clip pipeline,
and the planner's artefacts (demonstrations, BC model, SAC policy: whatever the planner class
names, ``planners.registry.artefacts``). A retrained planner or a
changed renderer changes the fingerprint, so its clips are rendered again instead of served
stale; motions whose fingerprint still matches are copied under fresh opaque ids.

A stale motion is planned again before it is rendered, and where the motion planned now is the
shipped trajectory sample for sample (to rounding: ``SAME_MOTION_TOLERANCE``), the renderer and
what it draws are unchanged (``RENDER_SOURCES``: each entry's ``render_key``) and both the
shipped check and the scene's legibility gap computed now pass, its shipped clips are what
rendering would make: they are copied too (``ShippedReuse``). So an edit to code that moves no
motion (an evaluation tool in ``planners/``, a new reward option off by default) re-renders
nothing on the machine that shipped the clips, and on another only the expert's motions (its
optimiser amplifies the rounding), and a retrained policy re-renders only its own.

The shipped files are public: whoever holds the repository can tell which shipped file shows
which condition. A deployment that must rule that out renders its own clips
(``legible clips build --force``, or ``build_catalogue(..., shipped_dir=None)``).

Regenerate after changing a planner or the renderer: ``python -m study.shipped_clips`` (every
shipped study file: the paper's study under native and under equal timing; ``--study FILE`` for one).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import tempfile
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from robot.paths import shipped_root
from study.definition import StudyDefinition

if TYPE_CHECKING:
    from robot.trajectory import Trajectory
    from study.catalogue_writer import CatalogueWriter
    from study.clip_pipeline import ClipCheck
    from study.clip_specs import ClipSpec

REPO_ROOT = Path(__file__).resolve().parents[1]
SHIPPED_CLIPS_DIR = REPO_ROOT / "data" / "shipped_clips"
MANIFEST = "manifest.json"
MANIFEST_FORMAT = "legible-shipped-clips/1"  # entries gained "trajectory" (optional: older sets lack it)
WORK_FORMAT = "clips-with-motions/1"
# What makes a clip's pixels besides its planner's artefacts: the robot model and renderer, the
# planners' code and the pipeline that times, colours and checks the clips.
CODE_SOURCES = ("robot", "planners", "study/clip_pipeline.py")
CODE_SUFFIXES = (".py", ".xml", ".stl", ".obj", ".png")
# The same motion planned twice differs by rounding: up to 3e-15 rad at a joint for the straight
# reach, SAC, RL-Mix and BC in the default study, planned on another machine (session 17 against
# session 16's clips). The expert's optimiser turns that rounding into paths up to 1.6e-4 rad
# (5e-5 m at the tool tip) apart, so its clips are rendered again there; planned again on the
# machine that shipped them, its motions were the same within this tolerance too.
SAME_MOTION_TOLERANCE = 1e-9
# What turns a timed motion into a clip's pixels and its visibility check: the renderer and the
# colour detection, the robot model and scene it draws, the camera, the trajectory format, the
# colours and the checks. ``tests/test_shipped_clips.py`` checks that the renderer imports nothing
# of the project's beyond these. The scene's legibility gap, the clip's other check, is computed
# again and compared instead.
RENDER_SOURCES = ("robot/render.py", "robot/render_pool.py", "robot/clip_pixels.py", "robot/model.py",
                  "robot/assets", "robot/viewpoint.py", "robot/scenario.py", "robot/trajectory.py", "robot/files.py",
                  "study/clip_pipeline.py", "study/clip_rendering.py")


def _files(root: Path, entries: tuple[str | Path, ...], suffixes: tuple[str, ...] | None = None) -> list[Path]:
    out: list[Path] = []
    for entry in entries:
        path = root / entry
        candidates = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
        out += [p for p in candidates if p.exists() and "__pycache__" not in p.parts
                and (suffixes is None or p.suffix in suffixes)]
    return out


def _digest(root: Path, files: list[Path]) -> str:
    digest = hashlib.sha256()
    for path in files:
        name = path.relative_to(root) if path.is_relative_to(root) else path
        digest.update(str(name).encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def files_fingerprint(entries: tuple[str | Path, ...], root: Path = REPO_ROOT) -> str:
    """The fingerprint of files and folders (absolute, or relative to ``root``); missing ones are left out."""
    return _digest(root, _files(root, tuple(str(entry) for entry in entries)))


def code_fingerprint(root: Path = REPO_ROOT) -> str:
    return _digest(root, _files(root, CODE_SOURCES, CODE_SUFFIXES))


def render_fingerprint(root: Path = REPO_ROOT) -> str:
    return _digest(root, _files(root, RENDER_SOURCES))


def artefact_fingerprint(planner: str) -> str:
    """The planner's artefacts (``planners.registry.artefacts``), named relative to the shipped
    root, so that a checkout and an installed wheel agree."""
    from planners.registry import artefacts

    root = shipped_root()
    return _digest(root, _files(root, artefacts(planner)))


def _design(spec: ClipSpec, definition: StudyDefinition) -> dict[str, Any]:
    return {"role": spec.role, "planner": spec.planner, "viewpoint": spec.viewpoint,
            "repetition": spec.repetition, "scenario": json.loads(spec.scenario_json),
            "timing": definition.timing, "clip_seconds": definition.clip_seconds,
            "arrival_seconds": definition.arrival_seconds, "render": asdict(definition.render),
            "checks": asdict(definition.checks)}


def motion_fingerprint(spec: ClipSpec, definition: StudyDefinition, code: str, artefacts: str) -> str:
    """The fingerprint of one motion's clips (see the module doc)."""
    design = {**_design(spec, definition), "code": code, "artefacts": artefacts}
    return hashlib.sha256(json.dumps(design, sort_keys=True).encode()).hexdigest()


def render_key(spec: ClipSpec, definition: StudyDefinition, render_code: str) -> str:
    """What a motion's clips depend on besides the motion itself: its design and the renderer
    (``RENDER_SOURCES``), not the code and artefacts that planned it."""
    design = {**_design(spec, definition), "render_code": render_code}
    return hashlib.sha256(json.dumps(design, sort_keys=True).encode()).hexdigest()


class Fingerprints:
    """Fingerprints for one build (the code is hashed once, each planner's artefacts once)."""

    def __init__(self, definition: StudyDefinition, root: Path = REPO_ROOT):
        self.definition, self.root = definition, root
        self.code = code_fingerprint(root)
        self.render_code = render_fingerprint(root)
        self._artefacts: dict[str, str] = {}

    def __call__(self, spec: ClipSpec) -> str:
        if spec.planner not in self._artefacts:
            self._artefacts[spec.planner] = artefact_fingerprint(spec.planner)
        return motion_fingerprint(spec, self.definition, self.code, self._artefacts[spec.planner])

    def render_key(self, spec: ClipSpec) -> str:
        return render_key(spec, self.definition, self.render_code)


def load_manifest(folder: Path) -> dict[str, Any]:
    """The shipped motions of one study by fingerprint ({} where nothing usable is shipped)."""
    path = Path(folder) / MANIFEST
    if not path.exists():
        return {}
    data = json.loads(path.read_text())
    if data.get("format") != MANIFEST_FORMAT:
        return {}
    return {fp: entry for fp, entry in data["motions"].items()
            if all((Path(folder) / name).exists() for name in _entry_files(entry))}


def _entry_files(entry: dict[str, Any]) -> list[str]:
    """Every file a manifest entry names: its clips and, where shipped, its trajectory (.npz + .json)."""
    names = list(entry["files"].values())
    if entry.get("trajectory"):
        names += [entry["trajectory"], str(Path(entry["trajectory"]).with_suffix(".json"))]
    return names


def copy_shipped(writer: CatalogueWriter, specs: list[ClipSpec], folder: Path) -> list[ClipSpec]:
    """Copy the motions of ``specs`` shipped in ``folder`` whose fingerprint matches into
    ``writer``'s catalogue, under fresh opaque ids and the deployment's colours, their checks as
    shipped; returns the specs still to render."""
    from robot.trajectory import Trajectory
    from study import clip_pipeline as pipeline

    manifest = load_manifest(folder)
    fingerprints = Fingerprints(writer.definition) if manifest else None
    remaining = []
    for spec in specs:
        entry = manifest.get(fingerprints(spec)) if fingerprints else None
        if entry is None:
            remaining.append(spec)
            continue
        check = pipeline.ClipCheck(**{**(entry.get("check") or {}), "label": spec.label, "motion_key": spec.motion_key})
        if not writer.judge(spec, check):
            writer.finished(check.line() + " (shipped, refused)")
            continue
        trajectory = folder / entry["trajectory"] if entry.get("trajectory") else None
        _copy_entry(writer, spec, folder, entry, Trajectory.load(trajectory) if trajectory and trajectory.exists() else None)
        writer.finished(check.line() + " (shipped)")
    return remaining


def _copy_entry(writer: CatalogueWriter, spec: ClipSpec, folder: Path, entry: dict[str, Any],
                motion: Trajectory | None) -> None:
    """Register a shipped motion's clips in ``writer``'s catalogue with ``motion``: copied under
    fresh opaque ids, each colour assignment's file chosen by the deployment's colours."""
    from study import clip_pipeline as pipeline

    rows = []
    for assignment in pipeline.COLOR_ASSIGNMENTS:
        colors = writer.colors(spec, assignment)
        clip_id, path = writer.new_file()
        shutil.copyfile(folder / entry["files"][f"goal_{colors['goal']}"], path)
        rows.append(dict(id=clip_id, filename=path.name, color_assignment=assignment, goal_color=colors["goal"],
                         distraction_color=colors["distraction"], duration=entry["duration"],
                         frames=entry["frames"], fps=entry["fps"], width=entry["width"], height=entry["height"],
                         planner_success=entry["planner_success"]))
    writer.register(spec, rows, motion)
    writer.report.shipped += [row["id"] for row in rows]


def same_motion(a: Trajectory, b: Trajectory, tolerance: float = SAME_MOTION_TOLERANCE) -> bool:
    """Whether two trajectories are one motion sample for sample, up to floating-point rounding
    (``tolerance``, in s, rad, m and quaternion units): all a clip shows of them."""
    import numpy as np

    arrays = ("times", "joints", "tip_positions", "tip_orientations")
    return (a.planner == b.planner and a.success == b.success and a.scenario.to_dict() == b.scenario.to_dict()
            and all(getattr(a, name).shape == getattr(b, name).shape
                    and np.allclose(getattr(a, name), getattr(b, name), rtol=0.0, atol=tolerance) for name in arrays))


class ShippedReuse:
    """Shipped motions whose fingerprint no longer matches but whose clips still hold. The
    renderer calls it with each motion it has planned, timed and gap-checked; where the shipped
    entry with the same ``render_key`` holds this very motion (``same_motion``) and both its
    shipped check and today's gap check pass, the shipped clips are registered with the shipped
    trajectory, the one they were rendered from (True), and nothing is rendered. Entries shipped
    before ``render_key`` never match."""

    def __init__(self, folder: Path, definition: StudyDefinition, root: Path = REPO_ROOT):
        self.folder, self.definition = Path(folder), definition
        self.render_code = render_fingerprint(root)
        self.entries = {entry["render_key"]: entry for entry in load_manifest(self.folder).values()
                        if entry.get("render_key") and entry.get("trajectory")}

    def __call__(self, writer: CatalogueWriter, spec: ClipSpec, motion: Trajectory, check: ClipCheck) -> bool:
        from robot.trajectory import Trajectory
        from study import clip_pipeline as pipeline

        entry = self.entries.get(render_key(spec, self.definition, self.render_code))
        if entry is None or not check.passed:
            return False
        shipped_check = entry.get("check")
        if not shipped_check or shipped_check.get("failures"):  # reused only where it passed when shipped
            return False
        shipped = Trajectory.load(self.folder / entry["trajectory"])
        if not same_motion(shipped, motion):
            return False
        # Visibility as shipped (the same motion through the same renderer); the gap as computed now.
        visibility = {key: shipped_check[key] for key in ("visible_fraction", "hidden_at", "checked_until")
                      if key in shipped_check}
        reused = pipeline.ClipCheck(**visibility, label=spec.label, motion_key=spec.motion_key,
                                    legibility_gap=check.legibility_gap)
        writer.judge(spec, reused)
        _copy_entry(writer, spec, self.folder, entry, shipped)
        writer.finished(reused.line() + " (shipped: planned again, the same motion)")
        return True


def _build_fingerprint(definition: StudyDefinition) -> str:
    """Everything a ship build's clips depend on (code, every planner's artefacts, the study)."""
    planners = sorted({spec_planner for spec_planner in definition.planners}
                      | {extra.planner for extra in (definition.practice, definition.attention) if extra})
    # WORK_FORMAT: a work folder from before motions were stored beside the clips starts afresh.
    parts = [WORK_FORMAT, code_fingerprint(), json.dumps(definition.to_dict(), sort_keys=True)]
    parts += [artefact_fingerprint(name) for name in planners]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


def ship(definition: StudyDefinition, out_dir: Path = SHIPPED_CLIPS_DIR, workers: int | None = None,
         work_dir: Path | None = None, fresh: bool = False) -> Path:
    """Build every clip of ``definition`` and write them with their manifest to
    ``out_dir/<slug>/`` (replacing what was there). What is shipped there already and still
    holds is copied (the same fingerprint, or the same motion planned again: ``ShippedReuse``),
    the rest rendered; ``fresh`` renders everything. The build happens in ``work_dir`` (default:
    a temporary folder), so an interrupted run with a work folder resumes where it stopped; a
    work folder left by other code or artefacts is started afresh. A motion that fails its
    checks is shipped with its failures (a deployment's build refuses it unless allowed)."""
    from sqlmodel import Session, select

    from study.clip_motions import build_catalogue_with_motions, copy_motion
    from study.clip_specs import clip_key, clip_specs
    from study.db import make_engine
    from study.models import Clip

    target = Path(out_dir) / definition.slug
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(work_dir) if work_dir is not None else Path(tmp) / "work"
        stamp = work / "fingerprint"
        expected = _build_fingerprint(definition)
        if work.exists() and (not stamp.exists() or stamp.read_text() != expected):
            shutil.rmtree(work)
        work.mkdir(parents=True, exist_ok=True)
        stamp.write_text(expected)
        engine = make_engine(f"sqlite:///{work / 'ship.db'}")
        report, motion_report = build_catalogue_with_motions(
            engine, definition, work / "clips", shipped_dir=None if fresh else Path(out_dir), workers=workers,
            allow_weak=True,
            on_progress=lambda done, total, text: print(text, flush=True))
        engine.dispose()
        if report.missing:
            raise SystemExit(f"not shipping: planners {sorted(report.missing)} do not load")
        if motion_report.missing:  # a resumed work folder from before trajectories were stored
            raise SystemExit(f"not shipping: no trajectory for {motion_report.missing[:3]}...; delete {work} and ship again")
        for label in report.weak:
            print(f"warning: shipping a clip that fails its checks: {label}", flush=True)
        fingerprints = Fingerprints(definition)
        specs = {spec.key: spec for spec in clip_specs(definition)}
        motions: dict[str, Any] = {}
        staging = Path(tmp) / "ship"
        staging.mkdir()
        engine = make_engine(f"sqlite:///{work / 'ship.db'}")
        with Session(engine) as session:
            clips = list(session.exec(select(Clip).where(Clip.active == True)))  # noqa: E712
        checks = {check.motion_key: check for check in report.checks}
        stored = json.loads((work / "checks.json").read_text()) if (work / "checks.json").exists() else {}
        stored.update({key: asdict(check) for key, check in checks.items()})
        (work / "checks.json").write_text(json.dumps(stored))  # the checks of motions reused on a resumed run
        for clip in clips:
            spec = specs[clip_key(clip)]
            entry = motions.setdefault(fingerprints(spec), {
                "files": {}, "duration": clip.duration, "frames": clip.frames, "fps": clip.fps,
                "width": clip.width, "height": clip.height, "media_type": clip.media_type,
                "planner_success": clip.planner_success, "timing": clip.timing,
                "check": stored.get(spec.motion_key), "render_key": fingerprints.render_key(spec)})
            if "trajectory" not in entry:
                entry["trajectory"] = copy_motion(work / "clips", clip, staging / f"motion-{clip.motion_id}").name
            name = f"{clip.id}.{definition.render.format}"
            shutil.copyfile(work / "clips" / clip.filename, staging / name)
            entry["files"][f"goal_{clip.goal_color}"] = name
        engine.dispose()
        (staging / MANIFEST).write_text(json.dumps({"format": MANIFEST_FORMAT, "study": definition.slug,
                                                    "motions": motions}, indent=1, sort_keys=True))
        if target.exists():
            shutil.rmtree(target)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(staging, target)
    return target


def main(argv: list[str] | None = None) -> None:
    from study.definition import STUDY_FILES_DIR, load_study

    parser = argparse.ArgumentParser(description="Build the studies' clips and ship them under data/shipped_clips/ "
                                                 "(what is shipped and still holds is copied, the rest rendered).")
    parser.add_argument("--study", type=Path, action="append", default=None,
                        help="study file (repeat; default: every shipped study, study/*.toml: the paper's study under "
                             "native and under equal timing, so that `legible reproduce` renders neither)")
    parser.add_argument("--workers", type=int, default=None, help="render processes (default: one per core)")
    parser.add_argument("--work-dir", type=Path, default=REPO_ROOT / "data" / "runtime" / "ship",
                        help="where the builds happen, one folder per study (an interrupted run resumes there)")
    parser.add_argument("--fresh", action="store_true", help="render every clip, copying nothing shipped")
    args = parser.parse_args(argv)
    for path in args.study or sorted(STUDY_FILES_DIR.glob("*.toml")):
        definition = load_study(path)
        target = ship(definition, workers=args.workers, work_dir=args.work_dir / definition.slug, fresh=args.fresh)
        size = sum(p.stat().st_size for p in target.iterdir())
        print(f"shipped {len(list(target.glob('*.mp4')) + list(target.glob('*.webm')))} clips and "
              f"{len(list(target.glob('motion-*.npz')))} trajectories ({size / 1e6:.1f} MB) to {target}")


if __name__ == "__main__":
    main()
