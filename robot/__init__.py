"""The xArm6 in MuJoCo: model, viewpoints, the LegibleReach-v0 environment, trajectories and
clip rendering. Importing the package registers ``LegibleReach-v0`` with Gymnasium."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from gymnasium.envs.registration import register, registry  # noqa: E402

if "LegibleReach-v0" not in registry:
    register(id="LegibleReach-v0", entry_point="robot.env:LegibleReachEnv",
             max_episode_steps=None, disable_env_checker=False)
