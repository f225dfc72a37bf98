"""The 3D viewer as a server: real clients (viser's own websocket protocol, headless) connect,
find the robot's scene nodes, move the timeline and see the nodes move where MuJoCo's forward
kinematics of the trajectory puts them; each browser has its own session."""

from __future__ import annotations

import time

import mujoco
import numpy as np
import pytest

from app.viewer import ViewerApp, ViewerConfig
from app.viewer.belief import belief_curve, plot_series
from app.viewer.camera import camera_pose
from app.viewer.motion import StreamedStates
from app.viewer.playback import PlaybackClock
from planners.base import make_planner
from robot.legibility import confidence_time, projected_goal_probabilities
from robot.model import forward_kinematics, load_model
from robot.render import RenderConfig, probe_clip
from robot.scenario import Scenario
from robot.viewpoint import Viewpoint
from tests.viser_wire import WireClient

ARM_BODIES = ("link_base", "link1", "link2", "link3", "link4", "link5", "link6", "gripper")
BROKEN = "broken"
FAILS_MIDWAY = "fails-midway"


class _FailsMidwayPlanner:
    """A closed-loop planner whose simulation fails after a few streamed steps (as a planner
    with a bug would): zero torques rolled out with robot.rollout, then an error."""

    name = FAILS_MIDWAY
    streamed_steps = 0  # states handed to the viewer's on_step, over every instance

    def plan(self, scenario, on_step=None):
        from robot.env import LegibleReachEnv
        from robot.rollout import rollout

        def step(info):
            if on_step is not None:
                on_step(info)
                _FailsMidwayPlanner.streamed_steps += 1
            if info["time"] > 0.6:  # 15 steps, streamed over 75 ms at the fixture's 8x
                raise RuntimeError("the simulation became unstable")

        return rollout(LegibleReachEnv(max_steps=20), lambda obs, i: np.zeros(6), scenario, self.name, on_step=step)


def _factory(name: str):
    if name == BROKEN:
        raise FileNotFoundError("policy.zip is missing; train one first")
    if name == FAILS_MIDWAY:
        return _FailsMidwayPlanner()
    return make_planner(name)


@pytest.fixture(scope="module")
def viewer(tmp_path_factory):
    config = ViewerConfig(port=0, probe_planners=False, stream_speed=8.0,
                          clip_dir=tmp_path_factory.mktemp("clips"), clip=RenderConfig(width=160, height=128, fps=10))
    app = ViewerApp(config, planner_factory=_factory, planner_names=["straight", BROKEN, FAILS_MIDWAY, "rlmix"]).start()
    yield app
    app.stop()


def _connect(viewer: ViewerApp) -> tuple[WireClient, object]:
    """A new client and the session the viewer built for it."""
    before = set(viewer.sessions)
    c = WireClient(viewer.urls[0])
    c.wait_for(lambda m: m["type"] == "GuiUpdateMessage" and "Showing" in str(m["updates"].get("_markdown", "")), 30)
    deadline = time.monotonic() + 10
    while not set(viewer.sessions) - before and time.monotonic() < deadline:
        time.sleep(0.05)
    (key,) = set(viewer.sessions) - before
    return c, viewer.sessions[key]


@pytest.fixture(scope="module")
def connected(viewer):
    c, session = _connect(viewer)
    yield c, session
    c.close()


@pytest.fixture(scope="module")
def client(connected):
    return connected[0]


@pytest.fixture(scope="module")
def session(connected):
    return connected[1]


@pytest.fixture(scope="module")
def demo():
    """The motion the viewer starts with, planned here independently of the viewer."""
    return make_planner("straight").plan(Scenario.on_the_way("side"))


def _pose_after(client: WireClient, name: str, mark: int, timeout: float = 5.0) -> dict:
    client.wait_for(lambda m: m["type"] == "SetPositionMessage" and m["name"] == name, timeout, start=mark)
    time.sleep(0.1)  # the rest of the frame's messages
    return client.last_pose(name, mark)


def _markdown_after(client: WireClient, mark: int, needle: str, timeout: float = 10.0) -> str:
    m = client.wait_for(lambda m: m["type"] == "GuiUpdateMessage" and needle in str(m["updates"].get("_markdown", "")),
                        timeout, start=mark)
    return m["updates"]["_markdown"]


def _removed_after(client: WireClient, name: str, mark: int) -> bool:
    return any(m["type"] == "RemoveSceneNodeMessage" and m["name"] == name for m in client.snapshot()[mark:])


def test_scene_has_the_model_bodies(viewer, client, demo):
    nodes = client.scene_nodes()
    for body in ARM_BODIES + ("goal", "distraction", "world"):
        assert f"/robot/{body}" in nodes
    assert "/robot/world/table" in nodes and "/robot/link2/link2_arm" in nodes
    assert np.allclose(client.last_path("/paths/path"), demo.tip_positions, atol=1e-6)  # the initial straight reach
    mesh = next(m for m in client.snapshot() if m.get("name") == "/robot/goal/goal_object")
    rgba = viewer.model.geom_rgba[viewer.model.geom("goal_object").id]
    assert np.allclose(mesh["props"]["color"], 255 * rgba[:3], atol=1)  # the model's colour


def test_timeline_poses_are_forward_kinematics_of_the_trajectory(session, client, demo):
    model = load_model()  # a model and data of the test's own, not the viewer's
    data = mujoco.MjData(model)
    link6 = model.body("link6").id
    start_link6 = None
    for t in (0.0, 1.2, 3.6):  # sample times of the 25 Hz motion
        mark = client.mark()
        session.seek(0.5 if t == 0.0 else 0.0)  # so that the pose below is a change
        time.sleep(0.1)
        mark = client.mark()
        client.set_value("Timeline (s)", t)
        sent_link6 = _pose_after(client, "/robot/link6", mark)["position"]
        sent_tip = client.last_pose("/paths/tool_tip", mark)["position"]
        tip, _ = forward_kinematics(model, data, demo.joints_at(t))
        assert np.allclose(sent_link6, data.xpos[link6], atol=1e-6)
        assert np.allclose(sent_tip, tip, atol=1e-6)
        i = int(np.argmin(abs(demo.times - t)))
        assert np.allclose(sent_tip, demo.tip_positions[i], atol=1e-4)  # where the planner's simulation had it
        if start_link6 is None:
            start_link6 = sent_link6
    assert not np.allclose(start_link6, sent_link6, atol=1e-3)  # the arm did move
    assert session.state.clock.time == pytest.approx(3.6)


def test_timeline_marks_the_observers_confidence(session, client, demo):
    marks = {m["label"]: m["value"] for m in client.gui_widget("Timeline (s)")["props"]["_marks"]}
    t_conf, choice = confidence_time(demo, Viewpoint.preset("side"))
    assert marks["confident" if choice == 0 else "wrong"] == pytest.approx(t_conf, abs=0.005)
    assert marks[f"{demo.duration:.1f}"] == pytest.approx(demo.duration)


def test_play_streams_poses(session, client):
    session.seek(0.0)
    mark = client.mark()
    client.click("Play")
    time.sleep(1.0)
    client.click("Play")  # pause
    count = sum(1 for m in client.snapshot()[mark:] if m["type"] == "SetPositionMessage" and m["name"] == "/robot/link6")
    assert count >= 10
    assert 0.3 < session.state.clock.time < 2.5


def test_camera_buttons_match_the_viewpoint(client):
    client.report_camera(position=(2.0, -1.0, 1.5))  # the researcher orbited away
    time.sleep(0.2)
    mark = client.mark()
    client.click("Camera to viewpoint", "side")
    m = client.wait_for(lambda m: m["type"] == "SetCameraPositionMessage" and not m.get("initial"), start=mark)
    expected = camera_pose(Viewpoint.preset("side"))
    assert np.allclose(m["position"], expected.position)
    look = client.wait_for(lambda m: m["type"] == "SetCameraLookAtMessage" and not m.get("initial"), start=mark)
    assert np.allclose(look["look_at"], Viewpoint.preset("side").lookat)


def test_broken_planner_is_reported_and_the_motion_kept(session, client):
    shown = session.state.trajectory
    mark = client.mark()
    client.set_value("Planner", BROKEN)
    client.click("Plan now")
    text = _markdown_after(client, mark, "The motion shown is kept")  # the status, next to Plan now
    assert "broken is unavailable" in text and "policy.zip is missing" in text
    assert session.state.trajectory is shown
    assert np.allclose(client.last_path("/paths/path"), shown.tip_positions, atol=1e-6)
    client.set_value("Planner", "straight")


def test_a_plan_failing_midway_is_reported_and_the_motion_shown_before_comes_back(viewer, session, client):
    shown = session.state.trajectory
    mark, streamed_before = client.mark(), _FailsMidwayPlanner.streamed_steps
    client.set_value("Planner", FAILS_MIDWAY)
    client.click("Plan now")
    text = _markdown_after(client, mark, "kept", timeout=30.0)
    assert "could not plan" in text and "the simulation became unstable" in text
    viewer.worker.wait_idle()
    # it streamed a part of its motion before failing: counted where the viewer took it, since
    # viser may drop a node's superseded updates before they reach a slow client
    assert _FailsMidwayPlanner.streamed_steps - streamed_before >= 1
    streamed = [len(m["props"]["points"]) // 6 for m in client.snapshot()[mark:]
                if m["type"] == "LineSegmentsMessage" and m["name"] == "/paths/path"]
    assert streamed and streamed[-1] == len(shown) - 1  # and the last path drawn is the kept motion's
    assert session.state.trajectory is shown
    time.sleep(0.2)
    assert np.allclose(client.last_path("/paths/path"), shown.tip_positions, atol=1e-6)
    client.set_value("Planner", "straight")


def _status_folder(client: WireClient) -> str:
    """The label of the folder the status text sits in."""
    batch = client.snapshot()
    update = next(m for m in batch if m["type"] == "GuiUpdateMessage" and "Showing" in str(m["updates"].get("_markdown")))
    status = next(m for m in batch if m["type"] == "GuiMarkdownMessage" and m["uuid"] == update["uuid"])
    folder = next(m for m in batch if m["type"] == "GuiFolderMessage" and m["uuid"] == status["container_uuid"])
    return folder["props"]["label"]


def test_rlmix_on_a_custom_viewpoint_says_why_and_keeps_the_motion(viewer, session, client):
    assert _status_folder(client) == "Motion"  # next to Plan now, not below the plot
    shown = session.state.trajectory
    mark = client.mark()
    client.set_value("Viewpoint", "custom")
    client.set_value("Planner", "rlmix")
    time.sleep(0.3)
    client.click("Plan now")
    text = _markdown_after(client, mark, "kept", timeout=60.0)
    assert "side" in text and "top" in text and "custom" in text
    assert "ValueError" not in text
    viewer.worker.wait_idle()
    assert session.state.trajectory is shown and not _removed_after(client, "/paths/path", mark)
    assert np.allclose(client.last_path("/paths/path"), shown.tip_positions, atol=1e-6)
    client.set_value("Planner", "straight")
    client.set_value("Viewpoint", "side")


def test_plan_now_streams_states(viewer, session, client):
    mark = client.mark()
    client.set_value("Second planner", "straight")
    client.click("Plan now")
    _markdown_after(client, mark, "Planned", timeout=30.0)
    viewer.worker.wait_idle()
    batch = client.snapshot()[mark:]
    paths = [m for m in batch if m["type"] == "LineSegmentsMessage" and m["name"] == "/paths/path"]
    assert len(paths) > 5  # the path grew state by state (the server may coalesce a few)
    assert session.state.compare is not None and session.scene.ghost.visible
    client.set_value("Second planner", "none")


def test_save_clip_uses_the_study_renderer(viewer, session):
    assert session.save_clip()
    assert viewer.worker.wait_idle(120)
    assert session.last_clip is not None and session.last_clip.exists()
    assert session.last_clip.suffix == ".mp4"
    probe = probe_clip(session.last_clip)
    assert (probe["width"], probe["height"]) == (160, 128)
    assert probe["frames"] == round(session.state.trajectory.duration * 10)


def test_each_browser_has_its_own_motion_and_camera(viewer, session, client):
    other, other_session = _connect(viewer)
    try:
        assert other_session is not session
        session.seek(0.0)
        time.sleep(0.2)
        mark, other_mark = client.mark(), other.mark()
        other.set_value("Timeline (s)", 2.0)
        other.set_value("Planner", BROKEN)
        other.click("Camera to viewpoint", "top")  # the session started at side
        _pose_after(other, "/robot/link6", other_mark)
        other.wait_for(lambda m: m["type"] == "SetCameraPositionMessage", start=other_mark)
        time.sleep(0.5)
        assert other_session.state.clock.time == pytest.approx(2.0)
        assert session.state.clock.time == pytest.approx(0.0)
        seen = [m["type"] for m in client.snapshot()[mark:]]
        assert "SetPositionMessage" not in seen and "SetCameraPositionMessage" not in seen
        assert client.gui_value("Planner") == "straight" and session.gui.planner.value == "straight"
    finally:
        other.close()
    deadline = time.monotonic() + 10
    while other_session.key in viewer.sessions and time.monotonic() < deadline:
        time.sleep(0.05)
    assert other_session.key not in viewer.sessions and other_session.closed.is_set()


def test_streamed_belief_is_the_observer_of_robot_legibility(demo):
    """The live plot while a plan streams and the plot of the finished motion are one observer."""
    view = Viewpoint.preset("top")
    streamed = StreamedStates(demo.scenario, demo.planner)
    for t, q, tip, quat in zip(demo.times, demo.joints, demo.tip_positions, demo.tip_orientations, strict=False):
        streamed.add(t, q, tip, quat)
    live, finished = belief_curve(streamed.so_far(), view), belief_curve(demo, view)
    assert np.allclose(live.p_goal, finished.p_goal)
    assert np.allclose(finished.p_goal, projected_goal_probabilities(demo, view)[:, 0])
    assert (live.confidence_time, live.confidence_choice) == confidence_time(demo, view)


def test_belief_plot_grows_with_time():
    trajectory = make_planner("straight").plan(Scenario.on_the_way("side"))
    curve = belief_curve(trajectory, Viewpoint.preset("side"))
    early, full = plot_series(curve, now=1.0), plot_series(curve)
    assert len(early[0]) < len(full[0]) == len(trajectory)
    assert np.allclose(full[1] + full[2], 1.0)
    assert curve.confidence_time is not None
    assert np.nansum(full[3] > 0) == 1  # the confidence moment, marked once


def test_playback_clock():
    clock = PlaybackClock(duration=2.0, playing=True, speed=2.0, hold_at_end=0.5)
    assert clock.advance(0.5) == pytest.approx(1.0)
    assert clock.advance(1.0) == pytest.approx(2.0)
    clock.advance(0.6)  # held at the end, then looped
    assert clock.time == 0.0


def test_orthographic_camera_frames_the_same_height():
    view = Viewpoint.preset("top")
    pose = camera_pose(view)
    distance = np.linalg.norm(pose.position - pose.look_at)
    assert 2 * distance * np.tan(pose.fov / 2) == pytest.approx(view.ortho_height)
    assert np.allclose((pose.look_at - pose.position) / distance, view.forward)


class _ClosedLoopPlanner:
    """A stand-in learned planner: zero torques, rolled out with robot.rollout (5 steps)."""

    name = "zero"

    def plan(self, scenario, on_step=None):
        from robot.env import LegibleReachEnv
        from robot.rollout import rollout

        env = LegibleReachEnv(max_steps=5)
        return rollout(env, lambda obs, step: np.zeros(6), scenario, self.name, on_step=on_step)


def test_closed_loop_planners_stream_each_simulated_step():
    from app.viewer.planning import plan_streaming

    seen = []
    trajectory = plan_streaming(_ClosedLoopPlanner(), Scenario.on_the_way("top"), lambda t, q, tip: seen.append((t, tip)))
    assert len(seen) == len(trajectory) == 6  # the start state, then one per action
    assert np.allclose([t for t, _ in seen], trajectory.times)
    assert np.allclose([tip for _, tip in seen], trajectory.tip_positions)


def _outward_address() -> str | None:
    """This machine's address on its network (not loopback), if it has one."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.connect(("10.255.255.255", 1))  # no packet is sent; this only picks the route
            address = probe.getsockname()[0]
        except OSError:
            return None
    return None if address.startswith("127.") else address


def test_legible_view_listens_on_loopback_and_stops_cleanly_on_sigterm():
    import re
    import signal
    import socket
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "view", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline, output = time.time() + 120, ""
        while "press Ctrl+C" not in output and time.time() < deadline and proc.poll() is None:
            output += proc.stdout.readline()
        assert "viewer running" in output, output
        port = int(re.search(r"viewer running at http://127\.0\.0\.1:(\d+)", output).group(1))
        socket.create_connection(("127.0.0.1", port), timeout=5).close()
        outward = _outward_address()
        if outward is not None:  # the default listens on loopback only
            with pytest.raises(OSError):
                socket.create_connection((outward, port), timeout=2).close()
        proc.send_signal(signal.SIGTERM)
        rest, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, output + rest
    assert "viewer stopped" in rest


def test_a_viewpoint_refusal_explains_the_planner_not_its_limits_wrapper():
    """RL-Mix from a custom viewpoint: the refusal names the viewpoints it plans for and quotes
    RL-Mix's own description (make_planner wraps it in WithinLimits); any viewpoint is fine
    for a planner without ``supports``."""
    from app.viewer.jobs import viewpoint_refusal
    from planners.base import make_planner

    message = viewpoint_refusal(make_planner("rlmix"), "rlmix", Viewpoint(-45.0, 30.0))
    assert message is not None and "side and top" in message
    assert "told the other viewpoint" in message and "retimed" not in message
    assert viewpoint_refusal(make_planner("rlmix"), "rlmix", Viewpoint.preset("top")) is None
    assert viewpoint_refusal(make_planner("straight"), "straight", Viewpoint(-45.0, 30.0)) is None
