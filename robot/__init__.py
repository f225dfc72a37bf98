"""The xArm6 in MuJoCo: model, viewpoints, the LegibleReach environments, trajectories and
clip rendering. Importing the package registers ``LegibleReach-v0``, ``-v1`` and ``-v2`` with
Gymnasium (v1 is the default one; v2 observes the time too; ``robot.env``'s docstring has the version history)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from gymnasium.envs.registration import register, registry  # noqa: E402

if "LegibleReach-v0" not in registry:
    register(id="LegibleReach-v0", entry_point="robot.env:make_v0", max_episode_steps=None)
if "LegibleReach-v1" not in registry:
    register(id="LegibleReach-v1", entry_point="robot.env:LegibleReachEnv", max_episode_steps=None)
if "LegibleReach-v2" not in registry:
    register(id="LegibleReach-v2", entry_point="robot.env:make_v2", max_episode_steps=None)
