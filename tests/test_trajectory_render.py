import csv

import numpy as np
import pytest

from robot.kinematics import straight_reach
from robot.render import RenderConfig, probe_clip, render_clip
from robot.scenario import Scenario
from robot.trajectory import CSV_COLUMNS, Trajectory
from robot.viewpoint import Viewpoint


@pytest.fixture(scope="module")
def reach():
    return straight_reach(Scenario.on_the_way("side"), duration=2.0)


def test_straight_reach_reaches_the_goal(reach):
    assert reach.success
    assert np.linalg.norm(reach.tip_positions[-1] - reach.scenario.goal) < 1e-3


def test_save_load_round_trip_and_csv(tmp_path, reach):
    path = reach.save(tmp_path / "t")
    back = Trajectory.load(path)
    np.testing.assert_array_equal(back.joints, reach.joints)
    assert back.scenario == reach.scenario and back.planner == "straight"
    reach.to_csv(tmp_path / "t.csv")
    rows = list(csv.reader(open(tmp_path / "t.csv")))
    assert rows[0] == CSV_COLUMNS and len(rows) == len(reach) + 1
    assert float(rows[-1][CSV_COLUMNS.index("joint3")]) == pytest.approx(reach.joints[-1, 2])
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(ValueError, match="corrupt"):
        Trajectory.load(tmp_path / "bad")
    with pytest.raises(FileNotFoundError):
        Trajectory.load(tmp_path / "missing")


def test_metadata_with_numpy_values_saves_as_plain_json(tmp_path, reach):
    """Planners put NumPy numbers and arrays into a trajectory's metadata (robot.files.jsonable)."""
    from dataclasses import replace

    meta = {"peak": np.float32(1.5), "steps": np.int64(7), "kept": np.bool_(True), "told": ("side", 2),
            "arrival": {"tip": np.array([0.5, 0.1, 0.01])}}
    back = Trajectory.load(replace(reach, metadata=meta).save(tmp_path / "numpy"))
    assert back.metadata == {"peak": 1.5, "steps": 7, "kept": True, "told": ["side", 2],
                             "arrival": {"tip": [0.5, 0.1, 0.01]}}


def test_trajectory_validates_shapes():
    with pytest.raises(ValueError, match="joints"):
        Trajectory(np.arange(3.0), np.zeros((3, 5)), np.zeros((3, 3)), np.zeros((3, 4)),
                   Scenario.on_the_way(), "x", False)


@pytest.mark.parametrize("suffix", [".mp4", ".webm"])
def test_clip_has_the_motions_duration(tmp_path, reach, suffix):
    info = render_clip(reach, Viewpoint.preset("top"), tmp_path / f"clip{suffix}", RenderConfig(320, 240, 30))
    probe = probe_clip(info.path)
    assert probe["frames"] == info.frames == 60
    assert (probe["width"], probe["height"]) == (320, 240)
    assert probe["duration"] == pytest.approx(reach.duration, abs=1 / 30)
    assert not list(tmp_path.glob(".render-*")), "no temporary file may be left behind"


def test_clip_objects_look_alike_but_for_colour(tmp_path, reach):
    from robot.render import ClipRenderer

    r = ClipRenderer(RenderConfig(320, 240))
    r.prepare(reach, Viewpoint.preset("top"), {"goal": "orange", "distraction": "blue"})
    g, d = r.model.geom("goal_object"), r.model.geom("distraction_object")
    assert g.type == d.type and np.allclose(g.size, d.size)
    assert not np.allclose(g.rgba, d.rgba)
    with pytest.raises(ValueError):
        r.prepare(reach, Viewpoint.preset("top"), {"goal": "red", "distraction": "blue"})
    with pytest.raises(ValueError, match=".mp4"):
        r.render_clip(reach, Viewpoint.preset("top"), tmp_path / "clip.avi")
    r.close()


def _without_arm(renderer, qpos):
    """The same view with the arm's geoms (group 2) hidden: what the pixels are without the arm."""
    import mujoco

    option = mujoco.MjvOption()
    option.geomgroup[2] = 0
    renderer.data.qpos[:6] = qpos
    mujoco.mj_kinematics(renderer.model, renderer.data)
    mujoco.mj_camlight(renderer.model, renderer.data)
    renderer.renderer.update_scene(renderer.data, camera="viewpoint", scene_option=option)
    return renderer.renderer.render()


@pytest.mark.parametrize("view", ["side", "top"])
def test_clip_pixels_show_both_objects_and_the_arm_and_hold_the_final_pose(tmp_path, reach, view):
    from robot.clip_pixels import colour_pixel_counts
    from robot.render import OBJECT_PALETTE, ClipRenderer, read_clip_frames

    config = RenderConfig(320, 240, 10)
    colors = {"goal": "blue", "distraction": "orange"}
    path = tmp_path / "clip.mp4"
    info = render_clip(reach, Viewpoint.preset(view), path, config, colors, duration=3.0)
    frames, fps = read_clip_frames(path)
    # The 2 s reach fills a 3 s clip: the last second holds the final pose.
    assert len(frames) == info.frames == 30 and fps == 10
    assert np.abs(frames[-1].astype(int) - frames[-8].astype(int)).mean() < 1.0
    first = colour_pixel_counts(frames[0], OBJECT_PALETTE)
    assert first["blue"] > 15 and first["orange"] > 15, first
    renderer = ClipRenderer(config)
    try:
        renderer.prepare(reach, Viewpoint.preset(view), colors)
        for frame, q in ((frames[0], reach.joints[0]), (frames[-1], reach.joints[-1])):
            arm = np.abs(frame.astype(int) - _without_arm(renderer, q).astype(int)).max(axis=2) > 40
            assert arm.mean() > 0.01, f"the arm covers only {arm.mean():.2%} of the {view} frame"
    finally:
        renderer.close()
    moved = np.abs(frames[0].astype(int) - frames[-1].astype(int)).max(axis=2) > 40
    assert moved.mean() > 0.005, "the arm must be seen to move"
    last = colour_pixel_counts(frames[-1], OBJECT_PALETTE)
    if view == "top":
        # The paper's scene from above: the forearm ends over the near object (the distraction),
        # the occlusion `legible clips build` refuses; from the side both stay in view.
        assert last["orange"] < 0.5 * first["orange"]
    else:
        assert last["orange"] > 0.8 * first["orange"] and last["blue"] > 0.5 * first["blue"]
