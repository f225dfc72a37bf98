"""The MuJoCo model in a viser scene: one scene node per body (its geoms as child meshes),
posed each frame from MjData's body positions and orientations (``xpos``/``xquat``)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import viser

from app.viewer.geometry import BodyGeometry, body_geometries, descendants
from robot.model import START_QPOS

ARM_ROOT = "link_base"  # the xArm6 and its gripper hang below this body
OBJECT_BODIES = ("goal", "distraction")


@dataclass(frozen=True)
class RobotSceneStyle:
    prefix: str = "/robot"
    include_world: bool = True  # table and floor
    include_objects: bool = True  # goal and distraction
    opacity: float | None = None
    tint: tuple[float, float, float] | None = None  # replaces the geoms' colours (ghost arm)


def _rgb255(rgb) -> tuple[int, int, int]:
    r, g, b = (int(round(255 * min(1.0, max(0.0, c)))) for c in rgb[:3])
    return r, g, b


class RobotScene:
    """Body nodes of the scene model under ``style.prefix``; ``set_qpos`` moves them."""

    def __init__(self, scene: viser.SceneApi, model: mujoco.MjModel, style: RobotSceneStyle = RobotSceneStyle(),
                 geometries: list[BodyGeometry] | None = None):
        self.model, self.style = model, style
        self.data = mujoco.MjData(model)
        self._arm = descendants(model, ARM_ROOT)
        self._objects = {model.body(name).id for name in OBJECT_BODIES}
        self._mocap = {name: int(model.body(name).mocapid[0]) for name in OBJECT_BODIES}
        self.data.qpos[:6] = START_QPOS
        mujoco.mj_kinematics(model, self.data)
        self.nodes: dict[str, viser.FrameHandle] = {}
        self._moving: list[tuple[int, viser.FrameHandle]] = []
        for body in geometries if geometries is not None else body_geometries(model):
            if not self._wanted(body.body_id):
                continue
            node = self._add_body(scene, body)
            self.nodes[body.name] = node
            if body.body_id != 0:
                self._moving.append((body.body_id, node))

    def _wanted(self, body_id: int) -> bool:
        if body_id == 0:
            return self.style.include_world
        if body_id in self._objects:
            return self.style.include_objects
        return body_id in self._arm

    def _add_body(self, scene: viser.SceneApi, body: BodyGeometry) -> viser.FrameHandle:
        name = f"{self.style.prefix}/{body.name}"
        node = scene.add_frame(name, show_axes=False, position=self.data.xpos[body.body_id],
                               wxyz=self.data.xquat[body.body_id])
        for geom in body.geoms:
            rgba = geom.rgba
            color = _rgb255(self.style.tint if self.style.tint is not None else rgba)
            opacity = self.style.opacity if self.style.opacity is not None else (rgba[3] if rgba[3] < 1 else None)
            scene.add_mesh_simple(
                f"{name}/{geom.name}", np.asarray(geom.mesh.vertices, np.float32), np.asarray(geom.mesh.faces, np.uint32),
                color=color, opacity=opacity, flat_shading=geom.flat, side="double" if geom.flat else "front",
                cast_shadow=self.style.opacity is None, receive_shadow=body.body_id == 0)
        return node

    @property
    def moving_bodies(self) -> int:
        """How many body nodes each pose moves."""
        return len(self._moving)

    def set_objects(self, goal, distraction) -> None:
        self.data.mocap_pos[self._mocap["goal"]] = goal
        self.data.mocap_pos[self._mocap["distraction"]] = distraction

    def set_qpos(self, qpos: np.ndarray) -> None:
        """Pose every body node for joint angles ``qpos`` (kinematics only)."""
        self.data.qpos[:6] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        for body_id, node in self._moving:
            node.position = self.data.xpos[body_id]
            node.wxyz = self.data.xquat[body_id]

    def tool_tip(self) -> np.ndarray:
        return self.data.site("tool_tip").xpos.copy()

    @property
    def visible(self) -> bool:
        return all(node.visible for node in self.nodes.values())

    @visible.setter
    def visible(self, value: bool) -> None:
        for body_id, node in self._moving:
            if body_id in self._arm:
                node.visible = value
