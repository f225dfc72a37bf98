"""A Viewpoint as a viser camera, so the researcher sees exactly what a participant sees.

viser (1.1) has perspective cameras only. A perspective Viewpoint maps one to one (same
position, look-at point, image-up vector and vertical field of view). An orthographic preset
is approximated by a perspective camera far away along the same viewing ray, with the field of
view that frames the same visible height at the look-at point: at ``ORTHO_STANDOFF`` = 30 m the
scale across the 0.8 m deep workspace differs by under 3 %, and the image is otherwise the
orthographic one. viser's field of view is vertical like MuJoCo's; the horizontal extent
follows the browser window's aspect ratio instead of the clip's 4:3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import viser

from robot.viewpoint import Viewpoint

ORTHO_STANDOFF = 30.0  # m from the look-at point, for the orthographic approximation
NEAR_FRACTION = 0.1  # near plane at this fraction of the camera's distance to the look-at point
FAR_MARGIN = 5.0  # m beyond the look-at point


@dataclass(frozen=True)
class CameraPose:
    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    fov: float  # vertical, radians
    near: float
    far: float


def camera_pose(viewpoint: Viewpoint, ortho_standoff: float = ORTHO_STANDOFF) -> CameraPose:
    look_at = np.asarray(viewpoint.lookat, dtype=float)
    towards_camera = -viewpoint.forward
    if viewpoint.orthographic or viewpoint.distance is None:
        distance = ortho_standoff
        fov = 2.0 * np.arctan(0.5 * viewpoint.ortho_height / distance)
    else:
        distance = float(viewpoint.distance)
        fov = np.radians(viewpoint.fovy)
    return CameraPose(look_at + distance * towards_camera, look_at, viewpoint.up.copy(), float(fov),
                      NEAR_FRACTION * distance, distance + FAR_MARGIN)


def apply_to_client(client: viser.ClientHandle, pose: CameraPose) -> bool:
    """Move one browser's camera; False if it has not reported its camera yet (viser calls a
    client connected only after that, so a session's client always has)."""
    camera = client.camera
    try:
        with client.atomic():
            # Up first: the browser's orbit controls place the camera in the up vector's frame.
            camera.up_direction = pose.up
            camera.far = pose.far
            camera.near = pose.near
            camera.fov = pose.fov
            camera.position = pose.position
            camera.look_at = pose.look_at
    except AssertionError:  # viser asserts until the browser sent its first camera message
        return False
    return True


def set_initial(server: viser.ViserServer, pose: CameraPose) -> None:
    """The camera a browser starts with, before its session moves it."""
    initial = server.initial_camera
    initial.far, initial.near, initial.fov = pose.far, pose.near, pose.fov
    initial.position, initial.look_at, initial.up = pose.position, pose.look_at, pose.up
