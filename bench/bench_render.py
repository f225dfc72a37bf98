"""Clip rendering throughput: render_clip frames/s (render + H.264 encode) against bare
``mujoco.Renderer`` frames/s on the same scene and size, in the same run. Target >= 90%."""

import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from robot.kinematics import straight_reach  # noqa: E402
from robot.model import load_model  # noqa: E402
from robot.render import ClipRenderer, RenderConfig  # noqa: E402
from robot.scenario import Scenario  # noqa: E402
from robot.viewpoint import Viewpoint  # noqa: E402


def bare(trajectory, frames: int) -> float:
    model = load_model()
    data = mujoco.MjData(model)
    Viewpoint.preset("side").apply_to_camera(model)
    renderer = mujoco.Renderer(model, 480, 640)
    qs = trajectory.joints_at([trajectory.duration * i / frames for i in range(frames)])
    start = time.perf_counter()
    for q in qs:
        data.qpos[:6] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        renderer.update_scene(data, camera="viewpoint")
        renderer.render()
    rate = frames / (time.perf_counter() - start)
    renderer.close()
    return rate


def clip(trajectory, renderer: ClipRenderer, folder: Path) -> float:
    start = time.perf_counter()
    info = renderer.render_clip(trajectory, Viewpoint.preset("side"), folder / "bench.mp4")
    return info.frames / (time.perf_counter() - start)


if __name__ == "__main__":
    trajectory = straight_reach(Scenario.on_the_way("side"))
    frames = int(round(trajectory.duration * 30))
    renderer = ClipRenderer(RenderConfig())
    with tempfile.TemporaryDirectory() as folder:
        best_bare = best_clip = 0.0
        for _ in range(3):
            best_bare = max(best_bare, bare(trajectory, frames))
            best_clip = max(best_clip, clip(trajectory, renderer, Path(folder)))
    print(f"bare mujoco.Renderer 640x480 : {best_bare:6.1f} frames/s")
    print(f"render_clip (render + H.264) : {best_clip:6.1f} frames/s")
    print(f"clip / bare ratio            : {best_clip / best_bare:.2f}  (target >= 0.90)")
