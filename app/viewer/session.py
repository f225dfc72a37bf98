"""One browser's viewer: its own motion (``MotionState``), 3D scene (``SessionScene``) and
control panel (``ViewerGui``), built on viser's per-client handles (``client.scene``,
``client.gui``, ``client.camera``) so that two researchers looking at the same server never
move each other's arm or camera.

Threads: viser runs GUI callbacks on its thread pool, the app's frame loop calls ``tick``, and
the app's ``PlanningWorker`` runs the heavy jobs (``jobs``). All of them change this session's
state, scene and widgets only under ``self.lock``."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import viser

from app.viewer import camera as viewer_camera
from app.viewer import jobs
from app.viewer.belief import plot_series
from app.viewer.gui import NO_COMPARE, SCENARIO_KINDS, build_gui, plot_scales, rebuild_timeline
from app.viewer.motion import MotionState
from app.viewer.playback import PlaybackClock
from app.viewer.scene import SessionScene
from robot.scenario import Scenario
from robot.viewpoint import Viewpoint

if TYPE_CHECKING:
    from app.viewer.app import ViewerApp

EPISODE_SECONDS = 4.0  # the timeline's range before a motion is known (the env's 100 actions at 25 Hz)


class ViewerSession:
    def __init__(self, app: ViewerApp, client: viser.ClientHandle):
        cfg = app.config
        self.app, self.client = app, client
        self.lock = threading.RLock()
        self.closed = threading.Event()  # set when the browser goes; cancels its streaming plan
        self.last_clip: Path | None = None
        # "New random scenario": reproducible per session (the seed drawn is shown anyway).
        self._rng = np.random.default_rng([cfg.seed, client.client_id])
        self._plot_index = -1
        self._timeline_shape: tuple | None = None
        with self.lock, client.atomic():
            self.gui = build_gui(client.gui, app.planner_names, cfg.planner, cfg.viewpoint, cfg.scenario, cfg.seed,
                                 EPISODE_SECONDS)
            self.scene = SessionScene(client.scene, app.model, app.geometries)
            self.state = MotionState(self.scenario_from_gui(), clock=PlaybackClock(playing=cfg.autoplay))
            self.scene.show_scenario(self.state.scenario)
            initial, message = app.initial_motion(self.state.scenario)
            if initial is not None:
                self.state.show(initial)
            self.gui.play.label = "Pause" if self.state.clock.playing else "Play"
            self.refresh_view()
            self.status(message)
            self.show_planner_status(self.gui.planner.value)
            self._wire()
        self.camera_to(cfg.viewpoint)

    @property
    def key(self) -> int:
        return self.client.client_id

    # ------------------------------------------------------------------ GUI -> model
    def viewpoint_from_gui(self) -> Viewpoint:
        g = self.gui
        if g.viewpoint.value != "custom":
            return Viewpoint.preset(g.viewpoint.value)
        distance = float(g.distance.value)
        return Viewpoint(azimuth=float(g.azimuth.value), elevation=float(g.elevation.value),
                         distance=distance if distance > 0 else None)

    def scenario_from_gui(self) -> Scenario:
        view = self.viewpoint_from_gui()
        kind = SCENARIO_KINDS.index(self.gui.scenario.value)
        if kind == 2:
            return Scenario.sample(int(self.gui.seed.value), viewpoint=view)
        return Scenario.on_the_way(view, mirror=kind == 1)

    def _wire(self) -> None:
        g = self.gui
        g.planner.on_update(lambda _: self._on_planner())
        g.viewpoint.on_update(lambda _: self._on_viewpoint())
        for handle in (g.azimuth, g.elevation, g.distance):
            handle.on_update(lambda _: self._on_viewpoint() if g.viewpoint.value == "custom" else None)
        g.scenario.on_update(lambda _: self._on_scenario())
        g.seed.on_update(lambda _: self._on_scenario())
        g.random_seed.on_click(lambda _: self._random_scenario())
        g.plan_now.on_click(lambda _: self._pressed(self.plan_now))
        g.play.on_click(lambda _: self.toggle_play())
        # The timeline's callback is attached where the slider is (re)built: refresh_view.
        g.speed.on_update(lambda _: setattr(self.state.clock, "speed", float(g.speed.value)))
        g.camera.on_click(lambda event: self._pressed(self.camera_to, event.target.value))
        g.show_path.on_update(lambda _: setattr(self.scene.paths, "visible", bool(g.show_path.value)))
        g.show_projection.on_update(lambda _: setattr(self.scene.projection, "visible", bool(g.show_projection.value)))
        g.compare.on_update(lambda _: self._on_compare())
        g.show_ghost.on_update(lambda _: self._on_show_ghost())
        g.save_clip.on_click(lambda _: self._pressed(self.save_clip))

    @staticmethod
    def _pressed(action, *args) -> None:
        """Run a button's action; what it returns is for tests and scripts, not for viser."""
        action(*args)

    # ------------------------------------------------------------------ what the panel says
    def status(self, text: str) -> None:
        self.gui.status.content = text

    def show_planner_status(self, name: str) -> None:
        bank = self.app.planners
        if name in bank.errors:
            self.gui.planner_status.content = f"**{name} is unavailable:** {bank.status(name)}"
        else:
            self.gui.planner_status.content = f"_{name}: {bank.status(name)}_"

    def _on_planner(self) -> None:
        name = self.gui.planner.value
        self.show_planner_status(name)
        if name not in self.app.planners.errors:
            self.app.worker.submit((self.key, "load", name), lambda: jobs.load_planner(self, name))

    # ------------------------------------------------------------------ scenario and viewpoint
    def _on_scenario(self) -> None:
        with self.lock:
            scenario = self.scenario_from_gui()
            if scenario == self.state.scenario:
                return
            self.state.scenario = scenario
            self.state.clear()
            self.scene.show_scenario(scenario)
            self.refresh_view()
            self.status("Scenario changed: press **Plan now** to plan it.")

    def _random_scenario(self) -> None:
        with self.lock:
            self.gui.scenario.value = SCENARIO_KINDS[2]  # type: ignore[misc]  # viser's props class declares value read-only; the handle's setter exists
            self.gui.seed.value = int(self._rng.integers(0, 2**31 - 1))  # type: ignore[misc]  # viser's props class declares value read-only; the handle's setter exists
        self._on_scenario()

    def _on_viewpoint(self) -> None:
        g = self.gui
        for handle in (g.azimuth, g.elevation, g.distance):
            handle.visible = g.viewpoint.value == "custom"
        with self.lock:
            self.state.set_viewpoint(self.viewpoint_from_gui())
            self.refresh_view()

    def camera_to(self, which: str) -> bool:
        """Put this browser's camera at a viewpoint's own camera (the one its clips are filmed with)."""
        view = self.viewpoint_from_gui() if which == "custom" else Viewpoint.preset(which)
        return viewer_camera.apply_to_client(self.client, viewer_camera.camera_pose(view))

    # ------------------------------------------------------------------ state -> screen
    def refresh_view(self) -> None:
        """Paths, projection, timeline, belief text and plot for the state's motions."""
        with self.lock:
            s = self.state
            self.scene.draw_motion(s)
            duration = s.trajectory.duration if s.trajectory is not None else EPISODE_SECONDS
            shape = (duration, s.timeline_marks())
            if shape != self._timeline_shape:
                self._timeline_shape = shape
                rebuild_timeline(self.client.gui, self.gui, duration, shape[1], self._on_timeline)
                self.gui.plot.scales = plot_scales(duration)
            self.gui.belief_text.content = s.summary()
            self._update_plot(force=True)
            s.dirty = True

    def _update_plot(self, force: bool = False) -> None:
        s = self.state
        if s.belief is None:
            if force:
                self.gui.plot.data = (np.zeros(1), *(np.full(1, np.nan) for _ in range(4)))
            return
        index = int(np.searchsorted(s.belief.times, s.clock.time + 1e-9, side="right"))
        if index == self._plot_index and not force:
            return
        self._plot_index = index
        self.gui.plot.data = plot_series(s.belief, s.clock.time, s.compare_belief)

    def _on_show_ghost(self) -> None:
        with self.lock:
            self.scene.show_ghost = bool(self.gui.show_ghost.value)
            self.scene.update_ghost(self.state)

    # ------------------------------------------------------------------ playback
    def toggle_play(self) -> None:
        with self.lock:
            clock = self.state.clock
            if self.state.trajectory is None:
                return
            clock.playing = not clock.playing
            if clock.playing and clock.time >= clock.duration:
                clock.seek(0.0)
            self.gui.play.label = "Pause" if clock.playing else "Play"

    def seek(self, t: float) -> None:
        with self.lock:
            self.state.clock.seek(t)
            self.state.dirty = True

    def _on_timeline(self, event: viser.GuiEvent) -> None:
        if event.client is None:  # our own playback moving the slider
            return
        with self.lock:
            self.state.clock.playing = False
            self.gui.play.label = "Play"
            self.seek(float(event.target.value))

    def tick(self, wall_dt: float) -> None:
        with self.lock:
            s = self.state
            if s.streaming or s.trajectory is None:
                return
            before = s.clock.time
            now = s.clock.advance(wall_dt)
            if now == before and not s.dirty:
                return
            s.dirty = False
            self.render_frame(now)

    def render_frame(self, t: float) -> None:
        """Pose the arm (and the ghost) at time ``t`` of the shown motion and send it now."""
        with self.lock, self.client.atomic():
            self.scene.pose(self.state, t)
            self.gui.timeline.value = round(float(t), 2)  # type: ignore[misc]  # viser's props class declares value read-only; the handle's setter exists
            self._update_plot()
        self.client.flush()  # now rather than at the next 1/60 s message window

    # ------------------------------------------------------------------ work for the worker
    def plan_now(self) -> bool:
        """Queue a plan of the chosen planner (and the compared one) on the scenario; its
        states stream into this browser's scene as they come."""
        if not self.app.worker.submit((self.key, "plan"), lambda: jobs.plan(self)):
            self.status("Already planning: wait for it to finish.")
            return False
        if self.app.worker.jobs_ahead() > 1:
            self.status("Queued: the viewer is busy (loading planners, or another tab's plan or clip); "
                        "this plan starts next.")
        return True

    def _on_compare(self) -> None:
        name = self.gui.compare.value
        if name == NO_COMPARE:
            with self.lock:
                self.state.set_compare(None)
                self.refresh_view()
            self.status("Comparison off.")
            return
        self.app.worker.submit((self.key, "compare"), lambda: self.status(jobs.plan_compare(self, name)))

    def save_clip(self) -> bool:
        """Queue rendering the shown motion to a clip; False if there is nothing to render."""
        with self.lock:
            trajectory, view = self.state.trajectory, self.state.scenario.viewpoint
        if trajectory is None:
            self.status("Nothing to save: plan a motion first.")
            return False
        return self.app.worker.submit((self.key, "clip"), lambda: jobs.save_clip(self, trajectory, view))

    def close(self) -> None:
        self.closed.set()
