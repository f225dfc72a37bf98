"""The researcher's 3D viewer: a viser server showing the xArm6 scene, a motion played back on
it, and the Dragan observer's belief for the chosen viewpoint.

``ViewerApp`` wires the pieces together (scene: ``robot_scene``/``overlays``; widgets:
``gui``; clock: ``playback``; planners: ``planning``; camera: ``camera``; clips: ``clips``).
All scene and state changes happen under one lock: GUI callbacks (viser's thread pool), the
frame loop and the planning thread all take it.
"""

from __future__ import annotations

import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import viser

from app.viewer import camera as viewer_camera
from app.viewer.belief import BeliefCurve, belief_curve, partial_belief_curve, plot_series
from app.viewer.clips import CLIP_DIR, save_clip
from app.viewer.gui import NO_COMPARE, SCENARIO_KINDS, ViewerGui, build_gui, plot_scales
from app.viewer.overlays import COMPARE_COLOR, PATH_COLOR, TIP_RADIUS, ProjectionOverlay, draw_path
from app.viewer.planning import Pacer, PlannerBank, PlannerLoadError, available_planners, plan_streaming
from app.viewer.playback import FrameLoop, PlaybackClock
from app.viewer.robot_scene import RobotScene, RobotSceneStyle
from robot.model import START_QPOS, load_model
from robot.render import RenderConfig
from robot.scenario import Scenario
from robot.trajectory import Trajectory
from robot.viewpoint import Viewpoint

GHOST_STYLE = RobotSceneStyle(prefix="/ghost", include_world=False, include_objects=False, opacity=0.35,
                              tint=(0.18, 0.53, 0.67))


@dataclass
class ViewerConfig:
    host: str = "0.0.0.0"
    port: int = 8080  # 0: any free port
    planner: str = "straight"
    viewpoint: str = "side"  # side, top or custom
    scenario: int = 0  # index into gui.SCENARIO_KINDS
    seed: int = 0
    frame_rate: float = 60.0  # scene updates per second while playing
    stream_speed: float | None = 1.0  # "Plan now" streams states at this multiple of real time; None = unpaced
    probe_planners: bool = True  # try loading every planner at start, to list which work
    clip_dir: Path = CLIP_DIR
    clip: RenderConfig = field(default_factory=RenderConfig)  # the study's clip size and rate by default
    verbose: bool = False  # viser's own connection log
    autoplay: bool = False


@dataclass
class _Shown:
    """What the viewer currently shows."""

    scenario: Scenario
    trajectory: Trajectory | None = None
    compare: Trajectory | None = None
    belief: BeliefCurve | None = None
    compare_belief: BeliefCurve | None = None
    plot_index: int = -1
    streaming: bool = False
    dirty: bool = True
    messages: list[str] = field(default_factory=list)


class ViewerApp:
    """``planner_factory``/``planner_names`` replace the registry's (tests inject a broken one)."""

    def __init__(self, config: ViewerConfig = ViewerConfig(), planner_factory=None, planner_names: list[str] | None = None):
        self.config = config
        self._lock = threading.RLock()
        self.planners = PlannerBank(planner_factory) if planner_factory is not None else PlannerBank()
        self.planner_names = list(planner_names) if planner_names is not None else available_planners()
        if config.planner not in self.planner_names:
            raise ValueError(f"unknown planner {config.planner!r}; choose from {', '.join(self.planner_names)}")
        if config.viewpoint not in ("side", "top", "custom"):
            raise ValueError(f"viewpoint must be side, top or custom, got {config.viewpoint!r}")
        if not 0 <= config.scenario < len(SCENARIO_KINDS):
            raise ValueError(f"scenario must be 0..{len(SCENARIO_KINDS) - 1} ({'; '.join(SCENARIO_KINDS)})")
        self.model = load_model()
        self.server: viser.ViserServer | None = None
        self.clock = PlaybackClock(playing=config.autoplay)
        self._loop = FrameLoop(self._tick, config.frame_rate)
        self._planning = threading.Lock()
        self._rng = np.random.default_rng()
        self.last_clip: Path | None = None

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> "ViewerApp":
        cfg = self.config
        self.server = server = viser.ViserServer(host=cfg.host, port=cfg.port, label="legible-xarm viewer",
                                                 verbose=cfg.verbose)
        server.scene.set_up_direction("+z")
        self.robot = RobotScene(server.scene, self.model)
        self.ghost = RobotScene(server.scene, self.model, GHOST_STYLE)
        self.ghost.visible = False
        self.paths = server.scene.add_frame("/paths", show_axes=False)
        self.tip = server.scene.add_icosphere("/paths/tool_tip", radius=TIP_RADIUS, color=PATH_COLOR,
                                              position=self.robot.tool_tip(), cast_shadow=False)
        self.projection = ProjectionOverlay(server.scene)
        for role in ("goal", "distraction"):
            server.scene.add_label(f"/labels/{role}", role, position=(0, 0, 0))
        self.gui = build_gui(server.gui, self.planner_names, cfg.planner, cfg.viewpoint, cfg.scenario, cfg.seed, 4.0)
        self.state = _Shown(self.scenario_from_gui())
        self._wire(self.gui)
        self._show_scenario(self.state.scenario)
        self._update_planner_status()
        viewer_camera.apply_to_all(server, viewer_camera.camera_pose(self.viewpoint_from_gui()))
        self._plan_initial()
        self._loop.start()
        if cfg.probe_planners:
            threading.Thread(target=self._probe_planners, name="viewer-probe", daemon=True).start()
        return self

    def stop(self) -> None:
        self._loop.stop()
        if self.server is not None:
            self.server.stop()

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def urls(self) -> list[str]:
        host = self.config.host
        if host in ("0.0.0.0", "::", ""):
            names = ["localhost", socket.gethostname()]
        else:
            names = [host]
        return [f"http://{name}:{self.port}" for name in dict.fromkeys(names)]

    # ------------------------------------------------------------------ GUI -> model
    def viewpoint_from_gui(self) -> Viewpoint:
        g = self.gui
        if g.viewpoint.value != "custom":
            return Viewpoint.preset(g.viewpoint.value)
        distance = float(g.distance.value)
        return Viewpoint(azimuth=float(g.azimuth.value), elevation=float(g.elevation.value),
                         distance=distance if distance > 0 else None)

    def scenario_from_gui(self) -> Scenario:
        g, view = self.gui, self.viewpoint_from_gui()
        kind = SCENARIO_KINDS.index(g.scenario.value)
        if kind == 2:
            return Scenario.sample(int(g.seed.value), viewpoint=view)
        return Scenario.on_the_way(view, mirror=kind == 1)

    # ------------------------------------------------------------------ wiring
    def _wire(self, g: ViewerGui) -> None:
        g.planner.on_update(lambda _: self._update_planner_status(load=True))
        g.viewpoint.on_update(lambda _: self._on_viewpoint())
        for handle in (g.azimuth, g.elevation, g.distance):
            handle.on_update(lambda _: self._on_viewpoint() if g.viewpoint.value == "custom" else None)
        g.scenario.on_update(lambda _: self._on_scenario())
        g.seed.on_update(lambda _: self._on_scenario())
        g.random_seed.on_click(lambda _: self._random_scenario())
        g.plan_now.on_click(lambda _: self.plan_now())
        g.play.on_click(lambda _: self.toggle_play())
        g.timeline.on_update(self._on_timeline)
        g.speed.on_update(lambda _: setattr(self.clock, "speed", float(g.speed.value)))
        g.camera.on_click(lambda event: self.camera_to(event.target.value))
        g.show_path.on_update(lambda _: setattr(self.paths, "visible", bool(g.show_path.value)))
        g.show_projection.on_update(lambda _: self._on_projection())
        g.compare.on_update(lambda _: self._on_compare())
        g.show_ghost.on_update(lambda _: self._update_ghost_visibility())
        g.save_clip.on_click(lambda _: self.save_clip())

    def _status(self, text: str) -> None:
        self.gui.status.content = text

    def _update_planner_status(self, load: bool = False) -> None:
        name = self.gui.planner.value
        if load and name not in self.planners.errors:
            threading.Thread(target=self._load_planner, args=(name,), daemon=True).start()
        self._show_planner_status(name)

    def _load_planner(self, name: str) -> None:
        try:
            self.planners.get(name)
        except PlannerLoadError:
            pass
        if self.gui.planner.value == name:
            self._show_planner_status(name)

    def _show_planner_status(self, name: str) -> None:
        status = self.planners.status(name)
        if name in self.planners.errors:
            self.gui.planner_status.content = f"**{name} is unavailable:** {status}"
        else:
            self.gui.planner_status.content = f"_{name}: {status}_"

    def _probe_planners(self) -> None:
        self.planners.probe(self.planner_names)
        self._show_planner_status(self.gui.planner.value)

    # ------------------------------------------------------------------ scenario and viewpoint
    def _show_scenario(self, scenario: Scenario) -> None:
        with self._lock:
            self.robot.set_objects(scenario.goal, scenario.distraction)
            self.robot.set_qpos(START_QPOS)
            for role, position in (("goal", scenario.goal), ("distraction", scenario.distraction)):
                self.server.scene.add_label(f"/labels/{role}", role, position=np.asarray(position) + (0, 0, 0.05))

    def _on_scenario(self) -> None:
        with self._lock:
            scenario = self.scenario_from_gui()
            if scenario == self.state.scenario:
                return
            self.state.scenario = scenario
            self._clear_motion()
            self._show_scenario(scenario)
            self._status("Scenario changed: press **Plan now** to plan it.")

    def _random_scenario(self) -> None:
        seed = int(self._rng.integers(0, 2**31 - 1))
        with self._lock:
            self.gui.scenario.value = SCENARIO_KINDS[2]
            self.gui.seed.value = seed
        self._on_scenario()

    def _on_viewpoint(self) -> None:
        g = self.gui
        custom = g.viewpoint.value == "custom"
        for handle in (g.azimuth, g.elevation, g.distance):
            handle.visible = custom
        with self._lock:
            self.state.scenario = self.state.scenario.with_viewpoint(self.viewpoint_from_gui())
            self._refresh_analysis()

    def camera_to(self, which: str) -> int:
        """Put every client's camera at a viewpoint's own camera; returns how many moved."""
        if which == "custom":
            g = self.gui
            distance = float(g.distance.value)
            view = Viewpoint(float(g.azimuth.value), float(g.elevation.value), distance if distance > 0 else None)
        else:
            view = Viewpoint.preset(which)
        return viewer_camera.apply_to_all(self.server, viewer_camera.camera_pose(view))

    # ------------------------------------------------------------------ motion shown
    def _clear_motion(self) -> None:
        s = self.state
        s.trajectory = s.compare = s.belief = s.compare_belief = None
        s.plot_index = -1
        self.clock.playing = False
        self.clock.duration = 0.0
        self.clock.seek(0.0)
        self.server.scene.remove_by_name("/paths/path")
        self.server.scene.remove_by_name("/paths/compare_path")
        self.ghost.visible = False
        self.gui.play.label = "Play"
        self._refresh_analysis()

    def set_trajectory(self, trajectory: Trajectory, at_end: bool = False) -> None:
        """Show ``trajectory`` (replacing the current motion), paused at its start or end."""
        with self._lock:
            s = self.state
            s.trajectory = trajectory
            self.clock.duration = trajectory.duration
            self.clock.seek(trajectory.duration if at_end else 0.0)
            self.gui.timeline.max = max(trajectory.duration, 0.04)
            self.gui.plot.scales = plot_scales(trajectory.duration)
            draw_path(self.server.scene, "/paths/path", trajectory.tip_positions, PATH_COLOR)
            self._refresh_analysis()
            s.dirty = True

    def set_compare(self, trajectory: Trajectory | None) -> None:
        with self._lock:
            self.state.compare = trajectory
            if trajectory is None:
                self.server.scene.remove_by_name("/paths/compare_path")
            else:
                draw_path(self.server.scene, "/paths/compare_path", trajectory.tip_positions, COMPARE_COLOR)
            self._update_ghost_visibility()
            self._refresh_analysis()
            self.state.dirty = True

    def _update_ghost_visibility(self) -> None:
        self.ghost.visible = bool(self.gui.show_ghost.value) and self.state.compare is not None

    def _refresh_analysis(self) -> None:
        """Belief curves, plot, timeline marks and projection for the current motion and viewpoint."""
        s, view = self.state, self.state.scenario.viewpoint
        s.belief = belief_curve(s.trajectory, view) if s.trajectory is not None else None
        s.compare_belief = belief_curve(s.compare, view) if s.compare is not None else None
        s.plot_index = -1
        self._update_marks()
        self._update_belief_text()
        self._draw_projection()
        self._update_plot(force=True)

    def _update_marks(self) -> None:
        marks: list[tuple[float, str]] = [(0.0, "0")]
        b = self.state.belief
        if b is not None:
            marks.append((round(float(b.times[-1]), 2), f"{b.times[-1]:.1f}"))
            if b.confidence_time is not None:
                marks.append((round(b.confidence_time, 2), "confident" if b.confidence_choice == 0 else "wrong"))
        try:
            from viser._gui_api import _build_slider_marks

            self.gui.timeline._marks = _build_slider_marks(tuple(marks))
        except (ImportError, AttributeError):  # private in viser 1.1; marks are a nicety
            pass

    def _update_belief_text(self) -> None:
        s = self.state
        view = s.scenario.viewpoint.label
        if s.trajectory is None:
            self.gui.belief_text.content = f"_No motion yet (observer: {view})._"
            return
        planned = s.trajectory.scenario.viewpoint.label
        lines = [f"Observer at **{view}** (motion planned for {planned} by **{s.trajectory.planner}**).",
                 f"Legibility {s.belief.legibility:.3f}; {s.belief.confidence_label}."]
        if s.compare_belief is not None:
            lines.append(f"Compared **{s.compare.planner}**: legibility {s.compare_belief.legibility:.3f}; "
                         f"{s.compare_belief.confidence_label}.")
        self.gui.belief_text.content = "\n\n".join(lines)

    def _draw_projection(self) -> None:
        s = self.state
        path = s.trajectory.tip_positions if s.trajectory is not None else np.zeros((0, 3))
        compare = s.compare.tip_positions if s.compare is not None else None
        self.projection.draw(s.scenario.viewpoint, path, s.scenario.goal, s.scenario.distraction, compare)

    def _on_projection(self) -> None:
        with self._lock:
            self.projection.visible = bool(self.gui.show_projection.value)

    def _update_plot(self, force: bool = False) -> None:
        s = self.state
        if s.belief is None:
            if force:
                self.gui.plot.data = (np.zeros(1), *(np.full(1, np.nan) for _ in range(4)))
            return
        index = int(np.searchsorted(s.belief.times, self.clock.time + 1e-9, side="right"))
        if index == s.plot_index and not force:
            return
        s.plot_index = index
        self.gui.plot.data = plot_series(s.belief, self.clock.time, s.compare_belief)

    # ------------------------------------------------------------------ playback
    def toggle_play(self) -> None:
        with self._lock:
            if self.state.trajectory is None:
                return
            clock = self.clock
            clock.playing = not clock.playing
            if clock.playing and clock.time >= clock.duration:
                clock.seek(0.0)
            self.gui.play.label = "Pause" if clock.playing else "Play"

    def seek(self, t: float) -> None:
        with self._lock:
            self.clock.seek(t)
            self.state.dirty = True

    def _on_timeline(self, event: viser.GuiEvent) -> None:
        if event.client is None:  # our own playback moving the slider
            return
        with self._lock:
            self.clock.playing = False
            self.gui.play.label = "Play"
            self.clock.seek(float(self.gui.timeline.value))
            self.state.dirty = True

    def _tick(self, wall_dt: float) -> None:
        with self._lock:
            s = self.state
            if s.streaming or s.trajectory is None:
                return
            before = self.clock.time
            now = self.clock.advance(wall_dt)
            if now == before and not s.dirty:
                return
            s.dirty = False
            self.render_frame(now)

    def render_frame(self, t: float) -> None:
        """Pose the arm (and the ghost) at time ``t`` of the shown motion."""
        s = self.state
        with self._lock, self.server.atomic():
            self.robot.set_qpos(s.trajectory.joints_at(t))
            self.tip.position = self.robot.tool_tip()
            if s.compare is not None:
                self.ghost.set_qpos(s.compare.joints_at(t))
            self.gui.timeline.value = round(float(t), 2)
            self._update_plot()
        self.server.flush()  # send the frame now rather than at the next 1/60 s message window

    # ------------------------------------------------------------------ planning
    def _plan_initial(self) -> None:
        name = self.gui.planner.value
        try:
            trajectory = self.planners.get(name).plan(self.state.scenario)
        except PlannerLoadError as err:
            self._status(f"**Planner {name} is unavailable:** {err.summary}")
            self._show_planner_status(name)
            return
        except Exception as err:  # noqa: BLE001 (a failing planner is shown, not raised)
            self._status(f"**Planning with {name} failed:** {type(err).__name__}: {err}")
            return
        self.set_trajectory(trajectory)
        self._show_planner_status(name)
        self._status(f"Showing **{name}**. Press **Play**, or **Plan now** to watch it being planned.")

    def plan_now(self, wait: bool = False) -> threading.Thread | None:
        """Run the chosen planner (and the compared one) on the scenario in the background,
        streaming the states to the scene as they come."""
        if not self._planning.acquire(blocking=False):
            self._status("Already planning: wait for it to finish.")
            return None
        thread = threading.Thread(target=self._plan_worker, name="viewer-plan", daemon=True)
        thread.start()
        if wait:
            thread.join()
        return thread

    def _plan_worker(self) -> None:
        g = self.gui
        name, compare_name = g.planner.value, g.compare.value
        try:
            g.plan_now.disabled = True
            with self._lock:
                scenario = self.state.scenario = self.scenario_from_gui()
            try:
                planner = self.planners.get(name)
            except PlannerLoadError as err:
                self._status(f"**Planner {name} is unavailable:** {err.summary}")
                self._show_planner_status(name)
                return
            self._show_planner_status(name)
            with self._lock:
                self._clear_motion()
                self._show_scenario(scenario)
                self.state.streaming = True
            self._status(f"Planning with **{name}**: streaming its states...")
            times: list[float] = []
            tips: list[np.ndarray] = []

            def on_state(t: float, joints: np.ndarray, tip: np.ndarray) -> None:
                with self._lock, self.server.atomic():
                    times.append(t)
                    tips.append(tip)
                    self.robot.set_qpos(joints)
                    self.tip.position = self.robot.tool_tip()
                    draw_path(self.server.scene, "/paths/path", np.array(tips), PATH_COLOR)
                    self.gui.timeline.value = round(t, 2)
                    curve = partial_belief_curve(np.array(times), np.array(tips), scenario.goal, scenario.distraction,
                                                 scenario.viewpoint)
                    self.gui.plot.data = plot_series(curve)

            pacer = Pacer(self.config.stream_speed)
            started = time.perf_counter()
            trajectory = plan_streaming(planner, scenario, on_state, pacer)
            elapsed = time.perf_counter() - started
            with self._lock:
                self.state.streaming = False
                self.set_trajectory(trajectory, at_end=True)
            message = (f"Planned **{name}** in {elapsed:.1f} s: {len(trajectory)} states, "
                       f"{'reached' if trajectory.success else 'did not reach'} the goal.")
            if compare_name != NO_COMPARE:
                message += " " + self._plan_compare(compare_name, scenario)
            self._status(message)
        except Exception as err:  # noqa: BLE001 (shown in the GUI; the viewer keeps running)
            self._status(f"**Planning with {name} failed:** {type(err).__name__}: {err}")
        finally:
            with self._lock:
                self.state.streaming = False
                self.state.dirty = True
            g.plan_now.disabled = False
            self._planning.release()

    def _plan_compare(self, name: str, scenario: Scenario) -> str:
        try:
            trajectory = self.planners.get(name).plan(scenario)
        except PlannerLoadError as err:
            self.set_compare(None)
            return f"Compared planner **{name}** is unavailable: {err.summary}"
        except Exception as err:  # noqa: BLE001
            self.set_compare(None)
            return f"Compared planner **{name}** failed: {type(err).__name__}: {err}"
        self.set_compare(trajectory)
        return f"Compared with **{name}** (ghost arm, blue path)."

    def _on_compare(self) -> None:
        name = self.gui.compare.value
        if name == NO_COMPARE:
            self.set_compare(None)
            self._status("Comparison off.")
            return

        def work() -> None:
            with self._lock:
                scenario = self.state.trajectory.scenario if self.state.trajectory is not None else self.state.scenario
            self._status(self._plan_compare(name, scenario))

        threading.Thread(target=work, name="viewer-compare", daemon=True).start()

    # ------------------------------------------------------------------ clips
    def save_clip(self, wait: bool = False) -> threading.Thread | None:
        with self._lock:
            trajectory, view = self.state.trajectory, self.state.scenario.viewpoint
        if trajectory is None:
            self._status("Nothing to save: plan a motion first.")
            return None

        def work() -> None:
            self.gui.save_clip.disabled = True
            self._status(f"Rendering the clip from **{view.label}**...")
            try:
                info = save_clip(trajectory, view, self.config.clip_dir, self.config.clip)
            except Exception as err:  # noqa: BLE001
                self._status(f"**Saving the clip failed:** {type(err).__name__}: {err}")
            else:
                self.last_clip = info.path
                self._status(f"Saved clip `{info.path}` ({info.frames} frames, {info.duration:.1f} s, "
                             f"goal shown {info.object_colors['goal']}).")
                print(f"viewer: saved clip {info.path}", flush=True)
            finally:
                self.gui.save_clip.disabled = False

        thread = threading.Thread(target=work, name="viewer-clip", daemon=True)
        thread.start()
        if wait:
            thread.join()
        return thread
