"""The 3D viewer as a server: a real client (viser's own websocket protocol, headless) connects,
finds the robot's scene nodes, moves the timeline and sees the nodes move."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.viewer import ViewerApp, ViewerConfig
from app.viewer.belief import belief_curve, plot_series
from app.viewer.camera import camera_pose
from app.viewer.playback import PlaybackClock
from app.viewer.wire import WireClient
from planners.base import make_planner
from robot.render import RenderConfig, probe_clip
from robot.scenario import Scenario
from robot.viewpoint import Viewpoint

ARM_BODIES = ("link_base", "link1", "link2", "link3", "link4", "link5", "link6", "gripper")
BROKEN = "broken"


def _factory(name: str):
    if name == BROKEN:
        raise FileNotFoundError("policy.zip is missing; train one first")
    return make_planner(name)


@pytest.fixture(scope="module")
def viewer(tmp_path_factory):
    config = ViewerConfig(host="127.0.0.1", port=0, probe_planners=False, stream_speed=8.0,
                          clip_dir=tmp_path_factory.mktemp("clips"), clip=RenderConfig(width=160, height=128, fps=10))
    app = ViewerApp(config, planner_factory=_factory, planner_names=["straight", BROKEN]).start()
    yield app
    app.stop()


@pytest.fixture(scope="module")
def client(viewer):
    c = WireClient(viewer.urls[0])
    c.wait_for(lambda m: m["type"] == "ReplayDoneMessage")
    yield c
    c.close()


def _pose_after(client: WireClient, name: str, mark: int, timeout: float = 5.0) -> dict:
    client.wait_for(lambda m: m["type"] == "SetPositionMessage" and m["name"] == name, timeout, start=mark)
    time.sleep(0.1)  # the rest of the frame's messages
    return client.last_pose(name, mark)


def _markdown_after(client: WireClient, mark: int, needle: str, timeout: float = 10.0) -> str:
    m = client.wait_for(lambda m: m["type"] == "GuiUpdateMessage" and needle in str(m["updates"].get("_markdown", "")),
                        timeout, start=mark)
    return m["updates"]["_markdown"]


def test_scene_has_the_model_bodies(viewer, client):
    nodes = client.scene_nodes()
    for body in ARM_BODIES + ("goal", "distraction", "world"):
        assert f"/robot/{body}" in nodes
    assert "/robot/world/table" in nodes and "/robot/link2/link2_arm" in nodes
    assert "/paths/path" in nodes  # the tool-tip path of the initial straight reach
    mesh = next(m for m in client.snapshot() if m.get("name") == "/robot/goal/goal_object")
    rgba = viewer.model.geom_rgba[viewer.model.geom("goal_object").id]
    assert np.allclose(mesh["props"]["color"], 255 * rgba[:3], atol=1)  # the model's colour


def test_timeline_moves_the_robot(viewer, client):
    mark = client.mark()
    client.set_value("Timeline (s)", 0.0)
    viewer.seek(0.5)  # make sure the first pose below is a change, whatever state the fixture left
    start = _pose_after(client, "/robot/link6", mark)
    mark = client.mark()
    client.set_value("Timeline (s)", 3.5)
    end = _pose_after(client, "/robot/link6", mark)
    assert not np.allclose(start["position"], end["position"], atol=1e-3)
    assert viewer.clock.time == pytest.approx(3.5)
    # the pose sent is the model's: forward kinematics of the trajectory at that time
    expected = viewer.robot.data.xpos[viewer.model.body("link6").id]
    assert np.allclose(end["position"], expected, atol=1e-6)


def test_play_streams_poses(viewer, client):
    viewer.seek(0.0)
    mark = client.mark()
    client.click("Play")
    time.sleep(1.0)
    client.click("Play")  # pause
    count = sum(1 for m in client.snapshot()[mark:] if m["type"] == "SetPositionMessage" and m["name"] == "/robot/link6")
    assert count >= 10
    assert 0.3 < viewer.clock.time < 2.5


def test_camera_buttons_match_the_viewpoint(viewer, client):
    mark = client.mark()
    client.click("Camera to viewpoint", "side")
    m = client.wait_for(lambda m: m["type"] == "SetCameraPositionMessage" and not m.get("initial"), start=mark)
    expected = camera_pose(Viewpoint.preset("side"))
    assert np.allclose(m["position"], expected.position)
    look = client.wait_for(lambda m: m["type"] == "SetCameraLookAtMessage" and not m.get("initial"), start=mark)
    assert np.allclose(look["look_at"], Viewpoint.preset("side").lookat)


def test_broken_planner_is_reported_not_raised(viewer, client):
    mark = client.mark()
    client.set_value("Planner", BROKEN)
    client.click("Plan now")
    text = _markdown_after(client, mark, "unavailable")
    assert "policy.zip is missing" in text
    assert viewer.state.trajectory is not None  # the motion shown before is still there
    client.set_value("Planner", "straight")


def test_plan_now_streams_states(viewer, client):
    mark = client.mark()
    client.set_value("Second planner", "straight")
    client.click("Plan now")
    _markdown_after(client, mark, "Planned", timeout=20.0)
    batch = client.snapshot()[mark:]
    paths = [m for m in batch if m["type"] == "LineSegmentsMessage" and m["name"] == "/paths/path"]
    assert len(paths) > 5  # the path grew state by state (the server may coalesce a few)
    assert viewer.state.compare is not None and viewer.ghost.visible
    client.set_value("Second planner", "none")


def test_save_clip_uses_the_study_renderer(viewer, client):
    viewer.save_clip(wait=True)
    assert viewer.last_clip is not None and viewer.last_clip.exists()
    assert viewer.last_clip.suffix == ".mp4"
    probe = probe_clip(viewer.last_clip)
    assert (probe["width"], probe["height"]) == (160, 128)
    assert probe["frames"] == round(viewer.state.trajectory.duration * 10)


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


def test_legible_view_stops_cleanly_on_sigterm():
    import signal
    import subprocess
    import sys
    import time

    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "view", "--host", "127.0.0.1", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline, output = time.time() + 120, ""
        while "press Ctrl+C" not in output and time.time() < deadline and proc.poll() is None:
            output += proc.stdout.readline()
        assert "viewer running" in output, output
        proc.send_signal(signal.SIGTERM)
        rest, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, output + rest
    assert "viewer stopped" in rest
