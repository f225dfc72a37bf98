"""The researcher's 3D viewer: a viser server on which every browser gets its own session
(``session.ViewerSession``: its own motion, scene, camera and control panel) showing the xArm6
scene, a motion played back on it, and the Dragan observer's belief for the chosen viewpoint.

``ViewerApp`` owns what the sessions share: the server, the MuJoCo model and its meshes, the
planners (loaded once), the worker thread that plans and renders (``worker``), the frame loop
that advances every session's playback (``playback``), and the first motion every new session
starts with.
"""

from __future__ import annotations

import socket
import threading
from dataclasses import dataclass, field
from pathlib import Path

import viser

from app.viewer import camera as viewer_camera
from app.viewer.clips import CLIP_DIR
from app.viewer.geometry import body_geometries
from app.viewer.gui import CUSTOM_VIEW, SCENARIO_KINDS, VIEWPOINTS
from app.viewer.planning import PlannerBank, PlannerLoadError, available_planners
from app.viewer.playback import FrameLoop
from app.viewer.session import ViewerSession
from app.viewer.worker import PlanningWorker
from robot.model import load_model
from robot.render import RenderConfig
from robot.scenario import Scenario
from robot.trajectory import Trajectory
from robot.viewpoint import Viewpoint

LOOPBACK = "127.0.0.1"
EVERY_INTERFACE = ("0.0.0.0", "::", "")


@dataclass
class ViewerConfig:
    host: str = LOOPBACK  # this machine only; "0.0.0.0" opens the viewer to the network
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


class ViewerApp:
    """``planner_factory``/``planner_names`` replace the registry's (tests inject a broken one)."""

    def __init__(self, config: ViewerConfig = ViewerConfig(), planner_factory=None, planner_names: list[str] | None = None):
        self.config = config
        self.planners = PlannerBank(planner_factory) if planner_factory is not None else PlannerBank()
        self.planner_names = list(planner_names) if planner_names is not None else available_planners()
        if config.planner not in self.planner_names:
            raise ValueError(f"unknown planner {config.planner!r}; choose from {', '.join(self.planner_names)}")
        if config.viewpoint not in VIEWPOINTS:
            raise ValueError(f"viewpoint must be {', '.join(VIEWPOINTS[:-1])} or {VIEWPOINTS[-1]}, "
                             f"got {config.viewpoint!r}")
        if not 0 <= config.scenario < len(SCENARIO_KINDS):
            raise ValueError(f"scenario must be 0..{len(SCENARIO_KINDS) - 1} ({'; '.join(SCENARIO_KINDS)})")
        self.model = load_model()
        self.geometries = body_geometries(self.model)  # meshes built once, sent to each browser
        self.server: viser.ViserServer | None = None
        self.worker = PlanningWorker()
        self.sessions: dict[int, ViewerSession] = {}
        self._sessions_lock = threading.Lock()
        self._loop = FrameLoop(self._tick, config.frame_rate)
        self._initial: tuple[Scenario, Trajectory | None, str] | None = None

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> ViewerApp:
        cfg = self.config
        self._plan_initial()
        self.server = server = viser.ViserServer(host=cfg.host, port=cfg.port, label="legible-xarm viewer",
                                                 verbose=cfg.verbose)
        first_view = self._initial[0].viewpoint if self._initial is not None else Viewpoint.preset("side")
        viewer_camera.set_initial(server, viewer_camera.camera_pose(first_view))
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)
        self.worker.start()
        self._loop.start()
        if cfg.probe_planners:
            self.worker.submit("probe", self._probe_planners)
        return self

    def stop(self) -> bool:
        """Stop serving; False if the worker's running job did not end (``PlanningWorker.stop``)."""
        self._loop.stop()
        with self._sessions_lock:
            sessions = list(self.sessions.values())
        for session in sessions:
            session.close()
        finished = self.worker.stop()
        if self.server is not None:
            self.server.stop()
        return finished

    @property
    def port(self) -> int:
        if self.server is None:
            raise RuntimeError("the viewer is not started")
        return self.server.get_port()

    @property
    def urls(self) -> list[str]:
        host = self.config.host
        names = ["localhost", socket.gethostname()] if host in EVERY_INTERFACE else [host]
        return [f"http://{name}:{self.port}" for name in dict.fromkeys(names)]

    # ------------------------------------------------------------------ sessions
    def _connect(self, client: viser.ClientHandle) -> None:
        session = ViewerSession(self, client)
        with self._sessions_lock:
            self.sessions[client.client_id] = session

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._sessions_lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()

    @property
    def frames(self) -> int:
        """Frame-loop ticks so far (each advances every session)."""
        return self._loop.frames

    def session(self, client_id: int | None = None) -> ViewerSession:
        """The session of ``client_id`` (by default the newest one)."""
        with self._sessions_lock:
            if not self.sessions:
                raise LookupError("no browser is connected")
            return self.sessions[client_id if client_id is not None else max(self.sessions)]

    def _tick(self, wall_dt: float) -> None:
        with self._sessions_lock:
            sessions = list(self.sessions.values())
        for session in sessions:
            session.tick(wall_dt)

    # ------------------------------------------------------------------ planners
    def _plan_initial(self) -> None:
        """The motion every session starts with: the first planner on the configured scenario,
        planned once here so a new browser shows a motion at once."""
        cfg = self.config
        view = (Viewpoint.preset(cfg.viewpoint) if cfg.viewpoint != "custom"
                else Viewpoint(CUSTOM_VIEW[0], CUSTOM_VIEW[1], CUSTOM_VIEW[2] or None))
        scenario = (Scenario.sample(cfg.seed, viewpoint=view) if cfg.scenario == 2
                    else Scenario.on_the_way(view, mirror=cfg.scenario == 1))
        name = cfg.planner
        try:
            trajectory = self.planners.get(name).plan(scenario)
        except PlannerLoadError as err:
            self._initial = (scenario, None, f"**Planner {name} is unavailable:** {err.summary}")
        except Exception as err:  # noqa: BLE001 (a failing planner is shown, not raised)
            self._initial = (scenario, None, f"**{name} could not plan this scenario:** {err}")
        else:
            self._initial = (scenario, trajectory,
                             f"Showing **{name}**. Press **Play**, or **Plan now** to watch it being planned.")

    def initial_motion(self, scenario: Scenario) -> tuple[Trajectory | None, str]:
        """The first motion for a session whose panel shows ``scenario``, and what to say."""
        assert self._initial is not None, "start() plans the first motion"
        planned_for, trajectory, message = self._initial
        if scenario != planned_for:
            return None, "Press **Plan now** to plan this scenario."
        return trajectory, message

    def _probe_planners(self) -> None:
        self.planners.probe(self.planner_names, self.worker.stopping)
        with self._sessions_lock:
            sessions = list(self.sessions.values())
        for session in sessions:
            session.show_planner_status(session.gui.planner.value)
