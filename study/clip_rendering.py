"""Rendering a catalogue's new motions: each is planned with its planner, put on the study's
timing (``study.clip_pipeline.study_timed``), checked (its scene's expert-vs-straight legibility
gap; both objects visible until the arm arrives) and rendered in both colour assignments, in
parallel across cores (``robot.render_pool``). A planner that does not load is reported once and
its motions skipped; the other planners' motions are still rendered."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

import numpy as np

from robot.render import RenderConfig
from robot.render_pool import ClipFile, RenderJob, RenderResult, render_all
from robot.scenario import Scenario
from robot.trajectory import Trajectory
from robot.viewpoint import Viewpoint
from study import clip_pipeline as pipeline
from study.catalogue_writer import CatalogueWriter
from study.clip_specs import ClipSpec
from study.planner_loading import PlannerUnavailable, load_planner

if TYPE_CHECKING:
    from planners.base import Planner


class _SceneGaps:
    """Expert minus straight legibility per scene and view (the real planners, loaded once and
    cached; the gaps cached per scene)."""

    def __init__(self, writer: CatalogueWriter):
        self.writer = writer
        self.gaps: dict[str, float | str] = {}
        self.planners: dict[str, Planner] = {}

    def _planner(self, name: str) -> Planner:
        if name not in self.planners:
            self.planners[name] = load_planner(name, options=self.writer.definition.options_for(name))
        return self.planners[name]

    def __call__(self, spec: ClipSpec, scenario: Scenario) -> float | str:
        """The gap, or why it could not be computed."""
        definition = self.writer.definition
        if spec.scenario_json not in self.gaps:
            try:
                expert, straight = (pipeline.study_timed(self._planner(name).plan(scenario), definition)
                                    for name in ("expert", "straight"))
                self.gaps[spec.scenario_json] = pipeline.legibility_gap(expert, straight, definition.render.fps)
            except Exception as err:  # noqa: BLE001  (reported as a failed check)
                self.gaps[spec.scenario_json] = f"{type(err).__name__}: {err}"
        return self.gaps[spec.scenario_json]


def render_motions(writer: CatalogueWriter, specs: list[ClipSpec], planners: dict[str, Any] | None = None,
                   workers: int | None = None,
                   on_missing: Callable[[PlannerUnavailable], None] | None = None,
                   reuse: Callable[[CatalogueWriter, ClipSpec, Trajectory, pipeline.ClipCheck], bool] | None = None) -> None:
    """Plan, check and render ``specs`` into ``writer``'s catalogue (``planners``: objects to use
    instead of the shipped planners; the scene check always uses the real ones). ``reuse`` is
    offered each motion once planned, timed and gap-checked, and renders nothing where it
    registers clips for it itself (True: ``study.shipped_clips.ShippedReuse``)."""
    definition, report = writer.definition, writer.report
    r = definition.render
    config = RenderConfig(r.width, r.height, r.fps)
    scene_gap = _SceneGaps(writer)
    loaded: dict[str, Planner] = {}
    pending: dict[str, tuple[ClipSpec, Trajectory, pipeline.ClipCheck, list[tuple[int, str, ClipFile]]]] = {}

    def jobs() -> Iterator[RenderJob]:
        for spec in specs:
            if spec.planner in report.missing:
                continue
            if spec.planner not in loaded:
                try:
                    loaded[spec.planner] = load_planner(spec.planner, planners, definition.options_for(spec.planner))
                except PlannerUnavailable as err:
                    report.missing[spec.planner] = str(err)
                    if on_missing:
                        on_missing(err)
                    continue
            scenario = Scenario.from_dict(json.loads(spec.scenario_json))
            check = pipeline.ClipCheck(spec.label, spec.motion_key)
            try:
                timed = pipeline.study_timed(loaded[spec.planner].plan(scenario), definition)
            except ValueError as err:  # robot.timing.TimingError: no motion the arm can make
                check.failures.append(f"cannot time the motion: {err}")
                writer.judge(spec, check)
                writer.finished(check.line())
                continue
            if spec.role == "main":
                gap = scene_gap(spec, scenario)
                if isinstance(gap, str):
                    check.failures.append(f"cannot compute the scene's legibility gap ({gap})")
                else:
                    check.legibility_gap = gap
                    if gap < definition.checks.min_legibility_gap:
                        check.failures.append(f"the scene cannot tell a legible motion from a straight one "
                                              f"(gap {gap:.3f} < {definition.checks.min_legibility_gap:g})")
            if reuse is not None and reuse(writer, spec, timed, check):
                continue
            files = []
            for assignment in pipeline.COLOR_ASSIGNMENTS:
                clip_id, path = writer.new_file()
                files.append((assignment, clip_id, ClipFile(path, writer.colors(spec, assignment))))
            pending[spec.motion_key] = (spec, timed, check, files)
            yield RenderJob(spec.motion_key, timed, Viewpoint.parse(spec.viewpoint), config,
                            tuple(f for _, _, f in files), duration=definition.clip_seconds)

    def rendered(result: RenderResult) -> None:
        spec, timed, check, files = pending.pop(result.key)
        if result.error or result.pixel_counts is None:
            check.failures.append(f"rendering failed: {result.error or 'no object pixel counts'}")
        else:
            viewpoint = Viewpoint.parse(spec.viewpoint)
            times = timed.times[0] + np.arange(len(result.pixel_counts)) / r.fps
            window = pipeline.visibility_window(timed, viewpoint, times, definition.checks)
            pipeline.check_visibility(check, result.pixel_counts, {role: files[0][2].object_colors[role]
                                                                   for role in ("goal", "distraction")},
                                      times, window, definition.checks)
        keep_it = writer.judge(spec, check) and not result.error
        if keep_it:
            writer.register(spec, [dict(id=clip_id, filename=f.path.name, color_assignment=assignment,
                                        goal_color=f.object_colors["goal"],
                                        distraction_color=f.object_colors["distraction"], duration=info.duration,
                                        frames=info.frames, fps=info.fps, width=info.width, height=info.height,
                                        planner_success=bool(timed.success))
                                   for (assignment, clip_id, f), info in zip(files, result.infos, strict=False)],
                            timed)
        else:
            for _, _, f in files:
                f.path.unlink(missing_ok=True)
        retimed = timed.metadata.get("retimed")
        note = (f"; retimed to the arm's limits (peak joint speed {retimed['peak_joint_speed_before']:.2f} -> "
                f"{retimed['peak_joint_speed_after']:.2f} rad/s, tool {retimed['peak_tool_speed_before']:.2f} -> "
                f"{retimed['peak_tool_speed_after']:.2f} m/s)") if isinstance(retimed, dict) else ""
        writer.finished(f"{check.line()}{note} [{result.seconds:.1f} s{'' if keep_it else ', refused'}]")

    render_all(jobs(), workers, on_done=rendered)
