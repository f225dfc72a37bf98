import os

os.environ.setdefault("MUJOCO_GL", "egl")

import robot  # noqa: E402,F401  (registers LegibleReach-v0)
