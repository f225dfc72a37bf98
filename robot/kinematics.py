"""Inverse kinematics through the MuJoCo model, and the scripted straight-line reach that serves
as the legibility baseline (and the demo clip before any planner exists)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robot.model import START_QPOS, forward_kinematics, joint_limits, load_model, tool_tip_pose
from robot.scenario import Scenario
from robot.trajectory import SUCCESS_TOLERANCE, Trajectory, first_arrival


@dataclass(frozen=True)
class IKConfig:
    iterations: int = 60
    damping: float = 1e-3  # Levenberg-Marquardt damping of the least-squares step
    orientation_weight: float = 0.3  # metres per radian: how much the tool's pointing counts
    tolerance: float = 1e-4  # m
    max_step: float = 0.3  # rad per iteration


class InverseKinematics:
    """Damped least squares on the tool tip's position and orientation, within joint limits."""

    def __init__(self, model: mujoco.MjModel | None = None, config: IKConfig = IKConfig()):
        self.model = model or load_model()
        self.data = mujoco.MjData(self.model)
        self.config = config
        self.limits = joint_limits(self.model)
        self._site = self.model.site("tool_tip").id
        self._jacp = np.zeros((3, self.model.nv))
        self._jacr = np.zeros((3, self.model.nv))

    def solve(self, target_pos: np.ndarray, target_quat: np.ndarray | None, q_init: np.ndarray) -> tuple[np.ndarray, float]:
        """Joint angles that put the tool tip at ``target_pos`` (and ``target_quat`` if given);
        returns them and the remaining position error in metres."""
        cfg, q = self.config, np.array(q_init, dtype=float)
        err_pos = np.inf
        for _ in range(cfg.iterations):
            self.data.qpos[:6] = q
            mujoco.mj_kinematics(self.model, self.data)
            mujoco.mj_comPos(self.model, self.data)
            pos, quat = tool_tip_pose(self.model, self.data)
            err = [target_pos - pos]
            mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self._site)
            jac = [self._jacp[:, :6]]
            if target_quat is not None:
                rot_err = np.zeros(3)
                neg = np.empty(4)
                mujoco.mju_negQuat(neg, quat)
                diff = np.empty(4)
                mujoco.mju_mulQuat(diff, target_quat, neg)
                mujoco.mju_quat2Vel(rot_err, diff, 1.0)
                err.append(cfg.orientation_weight * rot_err)
                jac.append(cfg.orientation_weight * self._jacr[:, :6])
            e, J = np.concatenate(err), np.vstack(jac)
            err_pos = float(np.linalg.norm(err[0]))
            if err_pos < cfg.tolerance and (target_quat is None or np.linalg.norm(e[3:]) < 10 * cfg.tolerance):
                break
            dq = J.T @ np.linalg.solve(J @ J.T + cfg.damping * np.eye(len(e)), e)
            norm = np.linalg.norm(dq)
            if norm > cfg.max_step:
                dq *= cfg.max_step / norm
            q = np.clip(q + dq, self.limits[:, 0], self.limits[:, 1])
        return q, err_pos

    def follow(self, path: np.ndarray, target_quat: np.ndarray | None, q_init: np.ndarray) -> np.ndarray:
        """Joint angles for each point of a Cartesian tool-tip path, warm-started along it."""
        q, out = np.array(q_init, dtype=float), []
        for point in path:
            q, _ = self.solve(point, target_quat, q)
            out.append(q)
        return np.array(out)


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk time scaling of s in [0, 1]: starts and ends at rest."""
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def trajectory_from_joints(times: np.ndarray, joints: np.ndarray, scenario: Scenario, planner: str,
                           model: mujoco.MjModel | None = None, success_tolerance: float = SUCCESS_TOLERANCE,
                           metadata: dict | None = None) -> Trajectory:
    """Build a Trajectory from joint angles, filling in the tool-tip pose by forward kinematics;
    it succeeds if the tool tip comes within ``success_tolerance`` of the goal."""
    model = model or load_model()
    data = mujoco.MjData(model)
    poses = [forward_kinematics(model, data, q) for q in joints]
    tips = np.array([p for p, _ in poses])
    quats = np.array([q for _, q in poses])
    trajectory = Trajectory(times, joints, tips, quats, scenario, planner, False, metadata or {})
    trajectory.success = first_arrival(trajectory, success_tolerance) is not None
    return trajectory


def straight_reach(scenario: Scenario, duration: float = 4.0, rate: float = 25.0,
                   ik: InverseKinematics | None = None) -> Trajectory:
    """The tool tip moves on a straight line from the start pose to the goal (minimum-jerk
    timing), tool pointing down: the illegible baseline the planners must beat."""
    ik = ik or InverseKinematics()
    start_tip, start_quat = forward_kinematics(ik.model, ik.data, START_QPOS)
    times = np.arange(int(round(duration * rate)) + 1) / rate
    s = minimum_jerk(times / duration)[:, None]
    path = start_tip + s * (np.asarray(scenario.goal) - start_tip)
    joints = ik.follow(path, start_quat, START_QPOS)
    joints[0] = START_QPOS
    return trajectory_from_joints(times, joints, scenario, "straight", ik.model)
