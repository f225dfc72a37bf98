"""The heavy work of one browser's session, run on the app's ``PlanningWorker``: loading a
planner, planning with the states streamed into the scene, planning the compared motion, and
rendering a clip. Each job reports in words in the session's status text (next to the
buttons); none raises into the viewer, and a plan that fails leaves the motion shown before."""

from __future__ import annotations

import inspect
import time
from typing import TYPE_CHECKING

import numpy as np

from app.viewer.belief import belief_curve, plot_series
from app.viewer.clips import save_clip as render_viewer_clip
from app.viewer.gui import NO_COMPARE, VIEWPOINTS
from app.viewer.motion import StreamedStates
from app.viewer.planning import Pacer, PlannerLoadError, PlanningCancelled, plan_streaming
from planners.base import supports
from robot.scenario import Scenario
from robot.trajectory import Trajectory
from robot.viewpoint import Viewpoint

if TYPE_CHECKING:
    from app.viewer.session import ViewerSession

PRESETS = tuple(v for v in VIEWPOINTS if v != "custom")


def viewpoint_refusal(planner, name: str, viewpoint: Viewpoint) -> str | None:
    """Why ``planner`` cannot plan for ``viewpoint``, in words (None if it can). A planner
    that plans only for some viewpoints says so with ``supports(viewpoint)`` (RL-Mix: it is
    told the opposite preset, and only the presets have one)."""
    if supports(planner, viewpoint):
        return None
    presets = [p for p in PRESETS if supports(planner, Viewpoint.preset(p))]
    # The planner's own class, not make_planner's WithinLimits wrapper around it.
    doc = (inspect.getdoc(type(getattr(planner, "planner", planner))) or "").split("\n\n")[0].replace("\n", " ")
    only = f" It plans only for the {' and '.join(presets)} viewpoints." if presets else ""
    choose = f"Choose {' or '.join(presets)} as the viewpoint, or another planner." if presets else "Choose another planner."
    where = viewpoint.label if viewpoint.name in PRESETS else f"a custom viewpoint ({viewpoint.label})"
    return (f"**{name} cannot plan for the observer at {where}.**{only} {doc} {choose} "
            "The motion shown is kept.").replace("  ", " ")


def load_planner(session: ViewerSession, name: str) -> None:
    try:
        session.app.planners.get(name)
    except PlannerLoadError:
        pass  # the status below says why
    if session.gui.planner.value == name:
        session.show_planner_status(name)


def _get_planner(session: ViewerSession, name: str, scenario: Scenario, what: str):
    """The planner, or None after saying in the status why it cannot plan this scenario."""
    try:
        planner = session.app.planners.get(name)
    except PlannerLoadError as err:
        session.show_planner_status(session.gui.planner.value)
        session.status(f"**{what} {name} is unavailable:** {err.summary}. The motion shown is kept.")
        return None
    refusal = viewpoint_refusal(planner, name, scenario.viewpoint)
    if refusal is not None:
        session.status(refusal)
        return None
    return planner


def plan(session: ViewerSession) -> None:
    """Plan the chosen planner on the panel's scenario, streaming its states; then the compared one."""
    if session.closed.is_set():
        return
    g, state = session.gui, session.state
    name, compare_name = g.planner.value, g.compare.value
    g.plan_now.disabled = True
    try:
        with session.lock:
            scenario = session.scenario_from_gui()
        planner = _get_planner(session, name, scenario, "Planner")
        if planner is None:
            return
        session.show_planner_status(name)
        with session.lock:
            kept = (state.scenario, state.trajectory, state.compare)
            state.scenario = scenario
            state.clear()
            session.scene.show_scenario(scenario)
            session.refresh_view()
            state.streaming = True
        session.status(f"Planning with **{name}**: streaming its states...")
        started = time.perf_counter()
        try:
            trajectory = _stream(session, planner, name, scenario)
        except PlanningCancelled:
            return
        except Exception as err:  # noqa: BLE001 (a failing planner is reported, and the old motion comes back)
            _restore(session, *kept)
            session.status(f"**{name} could not plan this scenario:** {err} ({type(err).__name__}). "
                           "The motion shown before is kept.")
            return
        elapsed = time.perf_counter() - started
        with session.lock:
            state.streaming = False
            state.show(trajectory, at_end=True)
            session.refresh_view()
        message = (f"Planned **{name}** in {elapsed:.1f} s: {len(trajectory)} states, "
                   f"{'reached' if trajectory.success else 'did not reach'} the goal.")
        if compare_name != NO_COMPARE:
            message += " " + plan_compare(session, compare_name, scenario)
        session.status(message)
    finally:
        with session.lock:
            state.streaming = False
            state.dirty = True
        g.plan_now.disabled = False


def _stream(session: ViewerSession, planner, name: str, scenario: Scenario) -> Trajectory:
    streamed = StreamedStates(scenario, name)

    def on_state(t: float, joints: np.ndarray, tip: np.ndarray) -> None:
        with session.lock, session.client.atomic():
            _, quat = session.scene.pose_streamed(joints)
            streamed.add(t, joints, tip, quat)
            session.scene.draw_streamed_path(np.array(streamed.tips))
            session.gui.timeline.value = round(t, 2)  # type: ignore[misc]  # viser's props class declares value read-only; the handle's setter exists
            so_far = streamed.so_far()
            if so_far is not None:
                session.gui.plot.data = plot_series(belief_curve(so_far, scenario.viewpoint))

    pacer = Pacer(session.app.config.stream_speed, cancel=session.closed)
    return plan_streaming(planner, scenario, on_state, pacer)


def _restore(session: ViewerSession, scenario: Scenario, trajectory: Trajectory | None,
             compare: Trajectory | None) -> None:
    with session.lock:
        state = session.state
        state.streaming = False
        state.scenario = scenario
        session.scene.show_scenario(scenario)
        if trajectory is not None:
            state.show(trajectory)
        state.set_compare(compare)
        session.refresh_view()


def plan_compare(session: ViewerSession, name: str, scenario: Scenario | None = None) -> str:
    """Plan the compared planner (on the shown motion's scenario by default); returns what
    happened, in words."""
    state = session.state
    if scenario is None:
        with session.lock:
            scenario = state.trajectory.scenario if state.trajectory is not None else state.scenario
    trajectory = None
    try:
        planner = session.app.planners.get(name)
        refusal = viewpoint_refusal(planner, name, scenario.viewpoint)
        if refusal is not None:
            message = refusal.replace("The motion shown is kept.", "No comparison shown.")
        else:
            trajectory = planner.plan(scenario)
            message = f"Compared with **{name}** (ghost arm, blue path)."
    except PlannerLoadError as err:
        message = f"Compared planner **{name}** is unavailable: {err.summary}"
    except Exception as err:  # noqa: BLE001 (reported in words; the viewer keeps running)
        message = f"Compared planner **{name}** could not plan this scenario: {err}"
    with session.lock:
        state.set_compare(trajectory)
        session.refresh_view()
    return message


def save_clip(session: ViewerSession, trajectory: Trajectory, view: Viewpoint) -> None:
    cfg = session.app.config
    session.gui.save_clip.disabled = True
    session.status(f"Rendering the clip from **{view.label}**...")
    try:
        info = render_viewer_clip(trajectory, view, cfg.clip_dir, cfg.clip)
    except Exception as err:  # noqa: BLE001
        session.status(f"**Saving the clip failed:** {type(err).__name__}: {err}")
    else:
        session.last_clip = info.path
        session.status(f"Saved clip `{info.path}` ({info.frames} frames, {info.duration:.1f} s, "
                       f"goal shown {info.object_colors['goal']}).")
        print(f"viewer: saved clip {info.path}", flush=True)
    finally:
        session.gui.save_clip.disabled = False
