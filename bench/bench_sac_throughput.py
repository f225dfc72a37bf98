"""SAC training throughput (env steps/s with one gradient update per step) on LegibleReach-v0
against stable-baselines3 SAC with the same settings on Gymnasium's Reacher-v5, same run.
The ratio says how much our environment costs relative to a standard MuJoCo task."""

import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import torch  # noqa: E402
from stable_baselines3 import SAC  # noqa: E402

from planners.sac import SACConfig  # noqa: E402
from robot.env import LegibleReachEnv  # noqa: E402

STEPS = 1500
WARMUP = 300


def steps_per_second(env) -> float:
    c = SACConfig()
    model = SAC("MlpPolicy", env, buffer_size=50_000, batch_size=c.batch_size, gamma=c.gamma,
                learning_rate=c.learning_rate, learning_starts=WARMUP, policy_kwargs={"net_arch": list(c.net_arch)},
                seed=0, device="cpu", verbose=0)
    model.learn(WARMUP + 10)  # fill the buffer past learning_starts
    start = time.perf_counter()
    model.learn(STEPS, reset_num_timesteps=False)
    return STEPS / (time.perf_counter() - start)


if __name__ == "__main__":
    torch.set_num_threads(1)
    ours = steps_per_second(LegibleReachEnv())
    reacher = steps_per_second(gym.make("Reacher-v5"))
    print(f"SAC on Reacher-v5       : {reacher:6.1f} steps/s")
    print(f"SAC on LegibleReach-v0  : {ours:6.1f} steps/s")
    print(f"ours / Reacher ratio    : {ours / reacher:.2f}")
