"""The researcher's 3D viewer (viser): ``legible view`` starts it; see docs/viewer.md.

Modules, one job each: ``geometry`` (MuJoCo geoms -> meshes), ``robot_scene`` (body nodes posed
from MjData), ``overlays`` (paths, projected plane), ``camera`` (Viewpoint -> viser camera),
``belief`` (the Dragan observer's curve), ``playback`` (clock and frame loop), ``planning``
(loading planners, streaming plans), ``clips`` (Save clip), ``gui`` (widgets), ``app`` (wiring).
"""

from app.viewer.app import ViewerApp, ViewerConfig

__all__ = ["ViewerApp", "ViewerConfig"]
