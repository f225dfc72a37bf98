"""Why ``make_planner`` retimes SAC motions the env already holds within the limits.

The env governs every 2 ms physics step at 0.97 of the xArm6's limits, but a rollout keeps one
sample per action (25 Hz), and ``robot.timing``'s check and ``legible export`` play the joint
angles PCHIP-interpolated at 250 Hz between those samples. Where the path curves at full speed
that reconstruction runs faster than the simulated motion did. For each planner this plans
held-out scenes (seeds 10000+, as ``legible evaluate``) with its raw motion
(``make_planner(name, limits=None)``), records the governed pose at every physics step, and prints
the simulated peak tool-tip speed beside the peak of the 250 Hz reconstruction from samples of the
same motion taken at 25, 50 and 100 Hz, as ratios to the simulated peak, and how many motions
cross 1 m/s that way.

    .venv/bin/python bench/bench_record_rate.py [--episodes 10] [-p sac -p sac-v2-final]
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from contextlib import contextmanager

import mujoco
import numpy as np

from planners.base import make_planner
from planners.evaluate import EvaluationConfig
from robot.kinematics import trajectory_from_joints
from robot.limits import XARM6_LIMITS, motion_peaks
from robot.model import load_model
from robot.scenario import Scenario
from robot.timing import RetimingConfig, interpolated_peaks
from robot.viewpoint import Viewpoint

RATES = (25, 50, 100)  # Hz; the env's physics runs at 500 Hz
PLAY_RATE = RetimingConfig().check_rate  # Hz: the retiming check's, and the xArm export's stream


@contextmanager
def physics_poses() -> Iterator[list[np.ndarray]]:
    """The arm's pose before every ``mujoco.mj_step`` while inside: the env's governor rewrites
    the pose after each step, so the pose a step starts from is the governed one. The env keeps
    no record of its substeps, hence the wrapper."""
    poses: list[np.ndarray] = []
    real_step = mujoco.mj_step

    def recording_step(model, data, *args):
        poses.append(data.qpos[:6].copy())
        return real_step(model, data, *args)

    mujoco.mj_step = recording_step
    try:
        yield poses
    finally:
        mujoco.mj_step = real_step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=10, help="held-out scenes per view")
    parser.add_argument("-p", "--planner", action="append", help="planners (default: sac and sac-v2-final)")
    parser.add_argument("--view", action="append", help="viewpoints (default: side and top)")
    args = parser.parse_args()
    model = load_model()
    physics_dt = float(model.opt.timestep)
    limit = XARM6_LIMITS.tool_speed
    seed_base = EvaluationConfig().seed_base
    for name in args.planner or ["sac", "sac-v2-final"]:
        planner = make_planner(name, limits=None)
        simulated, played = [], {rate: [] for rate in RATES}
        for view in args.view or ["side", "top"]:
            for i in range(args.episodes):
                scenario = Scenario.sample(seed_base + i, viewpoint=Viewpoint.parse(view))
                with physics_poses() as poses:
                    trajectory = planner.plan(scenario)
                joints = np.vstack([np.array(poses), trajectory.joints[-1]])
                motion = trajectory_from_joints(np.arange(len(joints)) * physics_dt, joints, scenario, name, model)
                simulated.append(motion_peaks(motion.times, motion.joints, motion.tip_positions).tool_speed)
                for rate in RATES:
                    every = int(round(1.0 / (rate * physics_dt)))
                    record = trajectory_from_joints(motion.times[::every], motion.joints[::every], scenario, name, model)
                    played[rate].append(interpolated_peaks(record, PLAY_RATE).tool_speed)
        sim = np.array(simulated)
        print(f"{name}: {len(sim)} motions, simulated peak tool-tip speed {sim.max():.3f} m/s (limit {limit:g})")
        for rate in RATES:
            peaks = np.array(played[rate])
            ratio = peaks / sim
            print(f"  from {rate:3d} Hz samples, played at {PLAY_RATE:g} Hz: peak {peaks.max():.3f} m/s, "
                  f"ratio to simulated mean {ratio.mean():.3f} max {ratio.max():.3f}, over {limit:g} m/s in "
                  f"{int(np.sum(peaks > limit))}/{len(peaks)}")


if __name__ == "__main__":
    main()
