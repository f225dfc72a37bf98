"""``LegibleReach-v1`` (and ``-v0``, ``-v2``): the xArm6 reaches for a goal beside a distraction,
legibly for an observer at a given viewpoint.

Each episode samples a goal, a distraction (the paper's ranges, ``ScenarioSampling``) and a
viewpoint (side or top by default); ``reset(options={"scenario": ...})`` fixes them instead.

Action (``control_mode="torque"``, the default; Box(-1, 1, (6,))):
    joint torques as fractions of UFACTORY's effort limits (50, 50, 32, 32, 32, 20) N m
    (times ``torque_scale``, 1 by default), delivered through a DC-motor torque-speed line:
    the torque a joint gets falls linearly with its speed, to zero at ``max_joint_speed``
    (pi rad/s, the real xArm6's 180 deg/s), so no action drives a joint faster than the real
    arm can move (``max_joint_speed=None``: ideal torque sources, the paper's set-up),
    held for ``frame_skip`` = 20 physics steps of 2 ms (25 Hz), 100 actions per episode (4 s).
Action (``control_mode="position"``; Box(joint lower, joint upper, (6,))):
    joint targets in radians, tracked by position servos (the same actuators with PD gains,
    force-limited to the effort limits). Used by behaviour cloning and expert replay.

Observation (Box(-inf, inf, (36,)), float32; (37,) on v2):

=======  ============================================================  =========
index    quantity                                                      unit
=======  ============================================================  =========
0-5      joint angles joint1..joint6                                   rad
6-11     joint velocities x ``velocity_scale`` (0.1)                   rad/s/10
12-14    tool-tip position                                             m
15-18    tool-tip orientation quaternion (w, x, y, z)                  -
19-21    goal position                                                 m
22-24    distraction position                                          m
25-27    goal - tool tip                                               m
28-30    distraction - tool tip                                        m
31-32    distraction - tool tip, projected into the viewpoint's plane  m
33-35    viewpoint encoding: unit viewing direction                    -
36       v2 only: the episode's elapsed share, steps / ``max_steps``    -
=======  ============================================================  =========

Reward: Eq. 1 of the paper (``robot.reward``); ``info`` carries every term (``reward_goal``,
``reward_distraction``, ``reward_rotation``, ``reward_table``), the raw quantities (``d_goal``,
``d_distract``, ``e_rot``, ``tip_height``), ``is_success`` (tool tip within
``success_tolerance`` of the goal) and ``is_success_10cm`` (the paper's code's threshold).

Beyond the paper, two optional terms pay for what the observer at the viewpoint can infer
(``robot.reward``; both off by default: Eq. 1 as published), from P = P(goal | path so far), the
observer's Dragan posterior in the viewpoint's plane (``info["goal_belief"]``):

==============================  ===========================================  =====================
``info`` key                    term                                         weight
==============================  ===========================================  =====================
``reward_legibility``           w * (P - 0.5), every step                    ``legibility_weight``
``reward_legibility_progress``  W * (P_paid - 0.5) * new progress towards   ``legibility_progress_weight``
                                the goal (``info["progress"]``: the step's
                                share of the progress measure M, 0 when not
                                closer than ever; ``robot.reward``)
==============================  ===========================================  =====================

Beyond the paper too, ``RewardConfig.goal_distance_cap`` (None by default) replaces Eq. 1's goal
term -a1 * d_goal by ``reward_goal`` = -a1 * min(d_goal, c) plus ``reward_goal_shaping``, the
potential-based shaping k * a1 * (max(d_goal - c, 0) - gamma * max(d_goal' - c, 0)) from the
distance before the step to the one after it (k = ``goal_shaping_weight``, 1 by default): a pull
towards the goal, but a step away from it costs a1 * c however far, so a longer (more legible)
path is not charged by the second (``robot.reward``).
``RewardConfig.path_length_weight`` (0 by default) adds ``reward_path`` = -w_path times the
distance the tool tip moved in the step: the path's length is charged, not its duration.
``RewardConfig.goal_precision_weight`` (0 by default) adds ``reward_goal_precision`` =
w_prec * max(0, 1 - d_goal / r_prec), a bounded bonus for holding the tool tip within
``goal_precision_radius`` (3 cm) of the goal, where Eq. 1's goal term pulls too weakly to settle it;
with ``goal_precision_rule="closest"`` it is paid once, for each new closest approach (its sum over
an episode w_prec * max(0, 1 - min d_goal / r_prec)), so that it does not pay for arriving early;
with ``"final"`` (v2 only) it is paid over the episode's last ``goal_precision_final_steps`` (25)
steps only: for where the tool tip settles, which a policy can time because v2 observes the time.

How the progress term pays a step is ``RewardConfig.legibility_progress_rule``: by default the
progress is weighted as legibility under equal timing weights it (early progress counts most) and
the belief, taken as linear over the step, is integrated against that weight; ``"end"`` is the
first rule (the belief at the step's end, progress weighted uniformly), kept for its runs;
``"arc"`` measures the progress along the path travelled (s / (s + d_goal)), as equal timing
times it, instead of by the goal distance; ``"arc-approach"`` counts in s only the steps that
bring the tool tip closer to the goal than ever, so that jitter or a loop near the goal is not
paid as progress. With ``RewardConfig.progress_discount_compensation``
(off by default) the term pays the episode's step k (from 0) times gamma^-k
(``info["progress_compensation"]``), so that the learner's discount does not weigh the path's
early progress above its later progress.

Episodes are truncated after ``max_steps``; with ``terminate_on_success`` they end on success.

Version history:

* v2: v1 with the episode's time observed (index 36: steps taken / ``max_steps``), so that a
  reward paid by the step's place in the episode is Markov for the learner: the precision bonus's
  ``"final"`` rule, which needs it, and the progress term's discount compensation. Dynamics,
  limits and reward as v1; ``EnvConfig.v2()``. v1 policies cannot run on it (one input more).
* v1: the real xArm6's limits (``robot.limits.XARM6_LIMITS``) are enforced in torque mode by a
  speed governor after every 2 ms physics step, as the arm's own controller does: each joint's
  velocity change is capped by its acceleration limit and its speed by 180 deg/s, and the
  whole joint velocity is scaled down where the tool tip would move faster than 1 m/s
  (``EnvConfig.limits``, ``limit_margin``). The sampler checks the projected goal-distraction
  separation on the scene it returns (after mirroring). Optional legibility reward terms (per
  step; per unit of progress), both off by default; an optional capped, shaped goal term (off by
  default); an optional cost per metre of the tool tip's path (off by default); an optional bonus
  for holding the tool tip on the goal (off by default).
* v0: the motor model only (torque-speed line, joints peak near 3.3 rad/s, the tool tip up to
  about 1.9 m/s); ``EnvConfig.v0()``. Policies trained before v1 name no version in their
  ``config.json`` and run on v0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from robot.files import tuples_from_json
from robot.legibility import goal_probabilities
from robot.limits import XARM6_LIMITS, ArmLimits
from robot.model import EFFORT_LIMITS, START_QPOS, forward_kinematics, joint_limits, load_model, rotation_angle
from robot.reward import ARC_RULES, RewardConfig, progress_payment, remaining_progress, reward_from_quantities
from robot.scenario import Scenario, ScenarioSampling, sample_scenario
from robot.trajectory import PAPER_SUCCESS_TOLERANCE, SUCCESS_TOLERANCE
from robot.viewpoint import Viewpoint

OBSERVATION_SIZE = 36  # v0 and v1; v2 observes the time too (EnvConfig.observation_size)
TIME_OBSERVED_VERSIONS = ("v2",)
VERSIONS = ("v0", "v1", "v2")


@dataclass(frozen=True)
class EnvConfig:
    frame_skip: int = 20
    max_steps: int = 100
    control_mode: str = "torque"  # or "position"
    gravity_compensation: bool = True
    success_tolerance: float = SUCCESS_TOLERANCE  # 2 cm
    paper_success_tolerance: float = PAPER_SUCCESS_TOLERANCE  # the paper's code's 10 cm
    terminate_on_success: bool = False
    velocity_scale: float = 0.1
    # Torque actions of +-1 command torque_scale x the effort limits (1 = the full range).
    torque_scale: float = 1.0
    # No-load speed of the torque-speed line, rad/s; None = ideal torque sources.
    max_joint_speed: float | None = math.pi
    start_qpos: tuple[float, ...] = tuple(START_QPOS)
    start_noise: float = 0.0  # rad, uniform per joint around start_qpos
    position_kp: tuple[float, ...] = (600.0, 600.0, 400.0, 200.0, 150.0, 60.0)
    position_kv: tuple[float, ...] = (40.0, 40.0, 25.0, 10.0, 8.0, 3.0)
    sampling: ScenarioSampling = field(default_factory=ScenarioSampling)
    reward: RewardConfig = field(default_factory=RewardConfig)
    # v1: the real arm's limits, enforced in torque mode after every physics step (None = v0).
    limits: ArmLimits | None = XARM6_LIMITS
    # The governor aims this fraction below each limit, so that speeds measured by finite
    # differences over the recorded samples stay within the limits too.
    limit_margin: float = 0.97
    version: str = "v1"

    @classmethod
    def v0(cls, **overrides: Any) -> EnvConfig:
        """``LegibleReach-v0``: motor model, no speed governor."""
        return cls(**{"limits": None, "version": "v0", **overrides})

    @classmethod
    def v2(cls, **overrides: Any) -> EnvConfig:
        """``LegibleReach-v2``: v1 with the episode's elapsed share observed."""
        return cls(**{"version": "v2", **overrides})

    @classmethod
    def of_version(cls, version: str, **overrides: Any) -> EnvConfig:
        """The config of ``LegibleReach-{version}`` (``VERSIONS``), with ``overrides``."""
        return cls.v0(**overrides) if version == "v0" else cls(**{"version": version, **overrides})

    @property
    def time_observed(self) -> bool:
        """Whether the observation holds the episode's elapsed share (v2 on)."""
        return self.version in TIME_OBSERVED_VERSIONS

    @property
    def observation_size(self) -> int:
        """The length of the observation this config's env returns."""
        return OBSERVATION_SIZE + self.time_observed

    @property
    def env_id(self) -> str:
        """The Gymnasium id of the env this config makes (``LegibleReach-v1``, ``-v0``)."""
        return f"LegibleReach-{self.version}"

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EnvConfig:
        """The config written as ``data`` (``asdict``, as a ``config.json`` holds it; lists are
        read back as tuples). Fields left out take their defaults, except the version: a config
        that names none was written before v1 and means ``LegibleReach-v0``, and one with no
        ``max_joint_speed`` either predates the motor model (ideal torque sources). A reward with
        the progress term on and no ``legibility_progress_rule`` was trained with the first rule,
        ``"end"`` (``__post_init__``)."""
        if "version" not in data:
            return cls.v0(**{"max_joint_speed": None, **data})
        return cls(**data)

    def __post_init__(self) -> None:
        if self.control_mode not in ("torque", "position"):
            raise ValueError(f"control_mode must be 'torque' or 'position', got {self.control_mode!r}")
        if self.frame_skip < 1 or self.max_steps < 1:
            raise ValueError("frame_skip and max_steps must be positive")
        if not 0 < self.torque_scale <= 1:
            raise ValueError(f"torque_scale must lie in (0, 1], got {self.torque_scale}")
        if self.max_joint_speed is not None and self.max_joint_speed <= 0:
            raise ValueError(f"max_joint_speed must be positive or None, got {self.max_joint_speed}")
        if self.version not in VERSIONS:
            raise ValueError(f"version must be one of {', '.join(VERSIONS)}, got {self.version!r}")
        if not 0 < self.limit_margin <= 1:
            raise ValueError(f"limit_margin must lie in (0, 1], got {self.limit_margin}")
        # From a config.json: nested configs arrive as dicts, tuples (start_qpos, gains) as lists.
        for label, cls in (("limits", ArmLimits), ("sampling", ScenarioSampling), ("reward", RewardConfig)):
            value = getattr(self, label)
            if isinstance(value, dict):
                if label == "reward" and value.get("legibility_progress_weight") and "legibility_progress_rule" not in value:
                    value = {**value, "legibility_progress_rule": "end"}  # recorded before the rule existed
                object.__setattr__(self, label, cls(**{k: tuples_from_json(v) for k, v in value.items()}))
        for f in fields(self):
            if isinstance(getattr(self, f.name), list):
                object.__setattr__(self, f.name, tuples_from_json(getattr(self, f.name)))
        if self.reward.goal_precision_weight and self.reward.goal_precision_rule == "final" and not self.time_observed:
            raise ValueError(f"the precision bonus's final rule pays by the time left in the episode, which "
                             f"LegibleReach-{self.version}'s observation does not hold: use v2 (--env-version v2)")


def make_v0(**overrides: Any) -> LegibleReachEnv:
    """``LegibleReach-v0``: as trained before v1 (no speed governor)."""
    return LegibleReachEnv(EnvConfig.v0(), **overrides)


def make_v2(**overrides: Any) -> LegibleReachEnv:
    """``LegibleReach-v2``: v1 with the episode's elapsed share observed."""
    return LegibleReachEnv(EnvConfig.v2(), **overrides)


class LegibleReachEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, config: EnvConfig | None = None, render_mode: str | None = None, **overrides: Any):
        self.config = replace(config or EnvConfig(), **overrides)
        self.render_mode = render_mode
        self.model = load_model(self.config.gravity_compensation)
        self.data = mujoco.MjData(self.model)
        self._dt = self.model.opt.timestep * self.config.frame_skip
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self._dt)}
        self._limits = joint_limits(self.model)
        self._configure_actuators()
        self._goal_body = self.model.body("goal").mocapid[0]
        self._distraction_body = self.model.body("distraction").mocapid[0]
        self._time_observed = self.config.time_observed
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.config.observation_size,), dtype=np.float32)
        if self.config.control_mode == "torque":
            self.action_space = spaces.Box(-1.0, 1.0, (6,), dtype=np.float32)
        else:
            self.action_space = spaces.Box(self._limits[:, 0].astype(np.float32),
                                           self._limits[:, 1].astype(np.float32), dtype=np.float32)
        self._action_low = self.action_space.low.astype(float)
        self._action_high = self.action_space.high.astype(float)
        self._tip_site = self.model.site("tool_tip").id
        self._tip_quat = np.empty(4)
        self._jacp = np.zeros((3, self.model.nv))
        limits, margin = self.config.limits, self.config.limit_margin
        self._governed = limits is not None and self.config.control_mode == "torque"
        if limits is not None and self._governed:
            self._speed_cap = margin * limits.joint_speed_array
            self._velocity_step_cap = margin * limits.joint_acceleration_array * self.model.opt.timestep
            self._tool_speed_cap = margin * limits.tool_speed
        _, self._goal_quat = forward_kinematics(self.model, mujoco.MjData(self.model), np.asarray(self.config.start_qpos))
        self.scenario: Scenario | None = None
        self._viewpoint = Viewpoint.preset("side")  # the episode's, from reset() on
        self._steps = 0
        self._renderer: mujoco.Renderer | None = None

    @property
    def dt(self) -> float:
        return self._dt

    def _configure_actuators(self) -> None:
        m = self.model
        if self.config.control_mode == "torque":
            gear = EFFORT_LIMITS * self.config.torque_scale
            m.actuator_gear[:, 0] = gear
            if self.config.max_joint_speed is not None:
                # force = ctrl - qdot / max_speed (actuator units, times gear at the joint),
                # clamped to +-1: the full action stalls at max_joint_speed, braking is capped
                # at the effort limit. MuJoCo's implicitfast integrator treats the term implicitly.
                m.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
                m.actuator_biasprm[:, :3] = 0.0
                m.actuator_biasprm[:, 2] = -1.0 / (gear * self.config.max_joint_speed)
                m.actuator_forcelimited[:] = 1
                m.actuator_forcerange[:] = np.array([-1.0, 1.0])
            return
        kp, kv = np.asarray(self.config.position_kp), np.asarray(self.config.position_kv)
        m.actuator_gear[:, 0] = 1.0
        m.actuator_gainprm[:, 0] = kp
        m.actuator_biasprm[:, :3] = np.column_stack([np.zeros(6), -kp, -kv])
        m.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
        m.actuator_ctrlrange[:] = self._limits
        m.actuator_forcelimited[:] = 1
        m.actuator_forcerange[:] = np.column_stack([-EFFORT_LIMITS, EFFORT_LIMITS])

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        self.scenario = self._scenario_from(options, seed)
        self._viewpoint = self.scenario.viewpoint
        mujoco.mj_resetData(self.model, self.data)
        qpos = np.asarray(options.get("qpos", self.config.start_qpos), dtype=float)
        if self.config.start_noise > 0 and "qpos" not in options:
            qpos = qpos + self.np_random.uniform(-self.config.start_noise, self.config.start_noise, 6)
        self.data.qpos[:6] = np.clip(qpos, self._limits[:, 0], self._limits[:, 1])
        self._goal = np.asarray(self.scenario.goal, dtype=float)
        self._distraction = np.asarray(self.scenario.distraction, dtype=float)
        # Parts of the observation that stay fixed through an episode.
        self._obs_buffer = np.zeros(self.config.observation_size, dtype=np.float32)
        self._obs_buffer[19:22], self._obs_buffer[22:25] = self._goal, self._distraction
        self._obs_buffer[33:36] = self.scenario.viewpoint.encoding()
        self.data.mocap_pos[self._goal_body] = self.scenario.goal
        self.data.mocap_pos[self._distraction_body] = self.scenario.distraction
        if self.config.control_mode == "position":
            self.data.ctrl[:] = self.data.qpos[:6]
        mujoco.mj_forward(self.model, self.data)
        self._steps = 0
        self._start_tip_view = self.scenario.viewpoint.project(self.data.site_xpos[self._tip_site])
        # The progress term's rho = d_goal / d_goal(start), and its smallest value so far.
        self._start_d_goal = max(float(np.linalg.norm(self._goal - self.data.site_xpos[self._tip_site])), 1e-6)
        self._best_remaining = 1.0
        self._last_belief = 0.5  # the observer's belief before the tool tip has moved
        # The arc rules' s (the path travelled) and the path term's last tool-tip position; the
        # closest the tool tip has come, for "arc-approach", which counts only steps that beat it.
        self._last_tip, self._travelled = self.data.site_xpos[self._tip_site].copy(), 0.0
        self._closest_d_goal = self._start_d_goal
        self._last_d_goal = self._start_d_goal  # the capped goal term's shaping starts from here
        self._objects_view = self.scenario.viewpoint.project(np.array([self._goal, self._distraction]))
        return self._observe()

    def _scenario_from(self, options: dict[str, Any], seed: int | None) -> Scenario:
        if "scenario" in options:
            scenario = options["scenario"]
            return Scenario.from_dict(scenario) if isinstance(scenario, dict) else scenario
        viewpoint = options.get("viewpoint")
        if isinstance(viewpoint, str):
            viewpoint = Viewpoint.parse(viewpoint)
        sampled = sample_scenario(self.np_random, self.config.sampling, viewpoint=viewpoint, seed=seed)
        goal = options.get("goal", sampled.goal)
        distraction = options.get("distraction", sampled.distraction)
        return Scenario(tuple(goal), tuple(distraction), sampled.viewpoint, seed)

    def step(self, action):
        if self.scenario is None:
            raise RuntimeError("call reset() before step()")
        action = np.asarray(action, dtype=float)
        if action.shape != (6,):
            raise ValueError(f"action must have shape (6,), got {action.shape}")
        ctrl = self.data.ctrl
        np.minimum(action, self._action_high, out=ctrl)
        np.maximum(ctrl, self._action_low, out=ctrl)
        if self._governed:
            self._governed_steps()
        else:
            mujoco.mj_step(self.model, self.data, nstep=self.config.frame_skip)
        self._steps += 1
        obs, info = self._observe()
        terminated = bool(self.config.terminate_on_success and info["is_success"])
        truncated = self._steps >= self.config.max_steps
        return obs, info["reward"], terminated, truncated, info

    def _governed_steps(self) -> None:
        """``frame_skip`` physics steps, each under the arm controller's limits: the velocity
        the step integrated to has each joint's change capped by its acceleration limit and
        its speed by its speed limit, and is scaled as a whole (direction kept) where the tool
        tip would move faster than its limit; the joint angles are then integrated from that
        velocity (semi-implicit Euler, as MuJoCo does), so no position ever moves faster than
        the limits. The Jacobian is the one at the start of the 2 ms step."""
        m, d, qpos, qvel = self.model, self.data, self.data.qpos, self.data.qvel
        dt = m.opt.timestep
        for _ in range(self.config.frame_skip):
            q_before, v_before = qpos[:6].copy(), qvel[:6].copy()
            mujoco.mj_step(m, d)  # computes site poses at q_before, then integrates
            v = np.clip(qvel[:6], v_before - self._velocity_step_cap, v_before + self._velocity_step_cap)
            np.clip(v, -self._speed_cap, self._speed_cap, out=v)
            mujoco.mj_jacSite(m, d, self._jacp, None, self._tip_site)
            tip_velocity = self._jacp[:, :6] @ v
            tip_speed = math.sqrt(float(tip_velocity @ tip_velocity))
            if tip_speed > self._tool_speed_cap:
                v *= self._tool_speed_cap / tip_speed
            q = q_before + v * dt
            # The controller never drives a joint past its range: stop it there.
            outside = (q < self._limits[:, 0]) | (q > self._limits[:, 1])
            if outside.any():
                q = np.clip(q, self._limits[:, 0], self._limits[:, 1])
                v[outside] = 0.0
            qvel[:6] = v
            qpos[:6] = q

    def replay_observation(self, obs: np.ndarray) -> dict[str, Any]:
        """The ``info`` (every reward term) that reaching the state ``obs`` records would give, one
        step after the reset or the last observation replayed, without running the physics: the
        joint state and the tool tip's pose are taken from ``obs``, the episode's bookkeeping (the
        progress term's path, closest distance and belief) goes on as ``step`` would. For rewards
        of recorded transitions under another reward config (``planners.reward_relabel``)."""
        if self.scenario is None:
            raise RuntimeError("call reset() before replay_observation()")
        obs = np.asarray(obs, dtype=float)
        self.data.qpos[:6] = obs[0:6]
        self.data.qvel[:6] = obs[6:12] / self.config.velocity_scale
        self.data.site_xpos[self._tip_site] = obs[12:15]
        matrix = np.empty(9)
        mujoco.mju_quat2Mat(matrix, obs[15:19] / np.linalg.norm(obs[15:19]))
        self.data.site_xmat[self._tip_site] = matrix
        self._steps += 1
        return self._observe()[1]

    # ------------------------------------------------------------------ helpers
    def tool_tip(self) -> tuple[np.ndarray, np.ndarray]:
        """Tool-tip position and orientation quaternion (w, x, y, z), as fresh arrays."""
        mujoco.mju_mat2Quat(self._tip_quat, self.data.site_xmat[self._tip_site])
        return self.data.site_xpos[self._tip_site].copy(), self._tip_quat.copy()

    def _observe(self) -> tuple[np.ndarray, dict[str, Any]]:
        """Observation and info from one pass over the state: the tip pose and the projected
        tip-to-distraction offset feed both (this runs every step, so it stays lean)."""
        tip, quat = self.tool_tip()
        obs = self._obs_buffer
        obs[0:6] = self.data.qpos[:6]
        obs[6:12] = self.data.qvel[:6] * self.config.velocity_scale
        obs[12:15], obs[15:19] = tip, quat
        to_goal = self._goal - tip
        obs[25:28] = to_goal
        obs[28:31] = to_distraction = self._distraction - tip
        offset = self._viewpoint.project_offset(to_distraction, tip)
        obs[31:33] = offset
        if self._time_observed:
            obs[36] = self._steps / self.config.max_steps
        d_goal = math.sqrt(float(to_goal @ to_goal))
        reward = self.config.reward
        belief = progress = paid = step_travel = None
        rule = reward.legibility_progress_rule
        closest_before = self._closest_d_goal
        if reward.path_length_weight or (reward.legibility_progress_weight and rule in ARC_RULES):
            step_travel = math.dist(tip, self._last_tip)
            if rule != "arc-approach" or d_goal < closest_before:
                self._travelled += step_travel
            self._last_tip = tip.copy()
        self._closest_d_goal = min(closest_before, d_goal)
        if reward.needs_goal_belief:
            path = np.stack([self._start_tip_view, self._viewpoint.project(tip)])
            belief = float(goal_probabilities(path, self._objects_view, reward.legibility_rationality)[1, 0])
        if reward.legibility_progress_weight and belief is not None:  # the belief is computed whenever the term is on
            best = min(self._best_remaining, float(remaining_progress(reward.legibility_progress_rule, d_goal,
                                                                      self._start_d_goal, self._travelled)))
            paid, progress = progress_payment(reward.legibility_progress_rule, self._last_belief, belief,
                                              self._best_remaining, best)
            paid, progress = float(paid), float(progress)
            self._best_remaining, self._last_belief = best, belief
        info = reward_from_quantities(d_goal, math.hypot(offset[0], offset[1]),
                                      rotation_angle(quat, self._goal_quat), float(tip[2]), reward, belief, progress,
                                      paid, self._last_d_goal, step_travel, max(self._steps - 1, 0), closest_before,
                                      max(self.config.max_steps - self._steps, 0))
        self._last_d_goal = d_goal
        info["is_success"] = d_goal <= self.config.success_tolerance
        info["is_success_10cm"] = d_goal <= self.config.paper_success_tolerance
        info["time"] = self._steps * self._dt
        return obs.copy(), info

    def render(self):
        if self.render_mode != "rgb_array" or self.scenario is None:
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, 480, 640)
        self.scenario.viewpoint.apply_to_camera(self.model)
        mujoco.mj_camlight(self.model, self.data)
        self._renderer.update_scene(self.data, camera="viewpoint")
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
