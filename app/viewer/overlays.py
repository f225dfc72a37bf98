"""Lines and markers drawn over the robot: tool-tip paths, the tool-tip marker, object
labels, and the observer's projected plane with the path as the observer sees it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import viser

from robot.viewpoint import Viewpoint

PATH_COLOR = (230, 57, 70)
COMPARE_COLOR = (46, 134, 171)
PROJECTION_COLOR = (120, 60, 170)
PLANE_COLOR = (200, 190, 230)
PATH_THICKNESS = 0.006  # m (world units)
PROJECTED_THICKNESS = 0.004
TIP_RADIUS = 0.012
# The projected plane stands this far behind the look-at point (seen from the observer), so
# it does not cut through the arm; points are scaled onto it along the viewing rays.
PLANE_OFFSET = 0.6  # m
PLANE_MARGIN = 0.15  # m around the projected scene


def polyline_segments(points: np.ndarray) -> np.ndarray:
    """(N, 3) points -> (N-1, 2, 3) consecutive segments."""
    points = np.asarray(points, dtype=np.float32)
    return np.stack([points[:-1], points[1:]], axis=1)


def draw_path(scene: viser.SceneApi, name: str, points: np.ndarray, color, thickness: float = PATH_THICKNESS,
              visible: bool = True) -> None:
    """A polyline through ``points``; removed when it has fewer than two points."""
    points = np.asarray(points, dtype=float)
    if len(points) < 2:
        scene.remove_by_name(name)
        return
    scene.add_line_segments(name, polyline_segments(points), colors=color, thickness=thickness, visible=visible)


@dataclass(frozen=True)
class PlaneFrame:
    """Where the observer's image plane is drawn in 3D."""

    center: np.ndarray
    right: np.ndarray
    up: np.ndarray
    scale: float  # projected metres -> metres on the drawn plane

    def lift(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, dtype=float)
        return self.center + self.scale * (uv[..., :1] * self.right + uv[..., 1:2] * self.up)


def plane_frame(viewpoint: Viewpoint, offset: float = PLANE_OFFSET) -> PlaneFrame:
    center = np.asarray(viewpoint.lookat) + offset * viewpoint.forward
    # Orthographic: parallel rays, the plane shows the projection unscaled. Perspective: the
    # projection is measured at the look-at depth, so scale it out to the plane along the rays.
    distance = viewpoint.distance
    scale = 1.0 if viewpoint.orthographic or distance is None else (distance + offset) / distance
    return PlaneFrame(center, viewpoint.right, viewpoint.up, scale)


class ProjectionOverlay:
    """The observer's image plane with the projected path and objects on it, under one
    parent node whose visibility switches the whole overlay."""

    def __init__(self, scene: viser.SceneApi, prefix: str = "/projection", visible: bool = False):
        self.scene, self.prefix = scene, prefix
        self.root = scene.add_frame(prefix, show_axes=False, visible=visible)

    @property
    def visible(self) -> bool:
        return self.root.visible

    @visible.setter
    def visible(self, value: bool) -> None:
        self.root.visible = value

    def draw(self, viewpoint: Viewpoint, path: np.ndarray, goal, distraction, compare: np.ndarray | None = None) -> None:
        frame = plane_frame(viewpoint)
        objects = viewpoint.project(np.array([goal, distraction]))
        uv = viewpoint.project(path) if len(path) else np.zeros((0, 2))
        everything = np.vstack([uv, objects, viewpoint.project(np.zeros((1, 3)))])
        lo, hi = everything.min(axis=0) - PLANE_MARGIN, everything.max(axis=0) + PLANE_MARGIN
        corners = frame.lift(np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]))
        s, p = self.scene, self.prefix
        s.add_mesh_simple(f"{p}/plane", corners.astype(np.float32), np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
                          color=PLANE_COLOR, opacity=0.35, side="double", flat_shading=True,
                          cast_shadow=False, receive_shadow=False)
        s.add_line_segments(f"{p}/outline", polyline_segments(np.vstack([corners, corners[:1]])),
                            colors=PROJECTION_COLOR, thickness=0.003)
        draw_path(s, f"{p}/path", frame.lift(uv) if len(uv) else uv, PATH_COLOR, PROJECTED_THICKNESS)
        compare_uv = viewpoint.project(compare) if compare is not None and len(compare) else np.zeros((0, 2))
        draw_path(s, f"{p}/compare_path", frame.lift(compare_uv) if len(compare_uv) else compare_uv,
                  COMPARE_COLOR, PROJECTED_THICKNESS)
        for label, uv_obj, color in (("goal", objects[0], (51, 153, 230)), ("distraction", objects[1], (242, 153, 26))):
            s.add_icosphere(f"{p}/{label}", radius=0.02, color=color, position=frame.lift(uv_obj), cast_shadow=False)
