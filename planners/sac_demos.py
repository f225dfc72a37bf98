"""The expert's demonstrations as SAC experience: replayed through the env's own torque actions,
and mixed into every training batch.

SAC trained on Eq. 1 plus the progress legibility term does not find the expert's kind of path
from the side, although that term pays the expert's path more than the policy's own
(``bench/bench_reward_proxy.py``). Showing it that experience is the remedy measured here:

* ``track_demonstration`` drives ``LegibleReach`` (torque mode, the training env: its limits,
  motor line and reward) along a recorded joint path. Each 40 ms action is chosen by looking one
  step ahead on a copy of the physics: the joint angles and (weighted) velocities the step ends
  at are linearised in the action by finite differences and the least-squares action towards the
  recording's next sample is taken, clipped to the action box. The transitions are the env's
  own, so their rewards are exactly what training pays; nothing is recomputed by hand.
* ``DemoMixReplayBuffer`` keeps those transitions apart from the policy's own and fills a fixed
  fraction of every batch from them (half by default, as RLPD samples prior data), so that they
  are neither washed out as the buffer grows nor evicted.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import mujoco
import numpy as np
import torch
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from planners.demos import DemoLibrary, Demonstration
from robot.env import EnvConfig, LegibleReachEnv
from robot.kinematics import trajectory_from_joints
from robot.limits import XARM6_LIMITS
from robot.timing import retime_to_limits
from robot.trajectory import Trajectory


@dataclass
class DemoTransitions:
    """Transitions (s, a, r, s', terminated) of replayed demonstrations, one row per env step."""

    observations: np.ndarray  # (N, 36) float32
    actions: np.ndarray  # (N, 6) float32, in [-1, 1]
    rewards: np.ndarray  # (N,) float32
    next_observations: np.ndarray  # (N, 36) float32
    terminated: np.ndarray  # (N,) bool
    tracking_error: np.ndarray  # (demos,) largest tool-tip distance from the recording's, m
    reached: np.ndarray  # (demos,) whether the replay came within the env's success tolerance

    def __len__(self) -> int:
        return len(self.actions)

    @classmethod
    def concatenate(cls, parts: list[DemoTransitions]) -> DemoTransitions:
        if not parts:
            raise ValueError("no demonstrations to concatenate")
        return cls(*(np.concatenate([getattr(p, name) for p in parts]) for name in _FIELDS))


MAX_TRACKING_ERROR = 0.02  # m: replays further from the recorded tool-tip path are not shown


@dataclass(frozen=True)
class TrackingConfig:
    finite_difference: float = 0.05  # action step for the one-step linearisation
    velocity_weight: float = 0.04  # s: a velocity error of 1 rad/s weighs as 0.04 rad of angle
    damping: float = 1e-4  # Tikhonov term of the least-squares action
    refinements: int = 1  # Gauss-Newton passes after the first solve
    # The recording is first retimed (toppra, same path) within this fraction of the arm's speed
    # and acceleration limits: the motor's torque falls to zero at 180 deg/s, so a reference at
    # the limits cannot be followed, and a tracker that falls behind it saturates and diverges.
    headroom: float = 0.8  # 0.85 followed within 0.7 cm, 0.95 diverged on 14 of 20 demos


class _Lookahead:
    """One env step from a given physics state on a separate copy of the env."""

    def __init__(self, env: LegibleReachEnv):
        self.env = LegibleReachEnv(env.config)
        self.spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self.state = np.empty(mujoco.mj_stateSize(env.model, self.spec))

    def start(self, env: LegibleReachEnv) -> None:
        assert env.scenario is not None
        self.env.reset(options={"scenario": env.scenario})

    def capture(self, env: LegibleReachEnv) -> None:
        mujoco.mj_getState(env.model, env.data, self.state, self.spec)

    def ends_at(self, action: np.ndarray, velocity_weight: float) -> np.ndarray:
        mujoco.mj_setState(self.env.model, self.env.data, self.state, self.spec)
        self.env.step(action)
        return np.concatenate([self.env.data.qpos[:6], velocity_weight * self.env.data.qvel[:6]])


def track_demonstration(demo: Demonstration, env_config: EnvConfig,
                        config: TrackingConfig = TrackingConfig()) -> DemoTransitions:
    """Replay ``demo`` in ``LegibleReach`` under ``env_config`` (torque control) for one episode
    of ``max_steps`` actions; returns the env's transitions."""
    if env_config.control_mode != "torque":
        raise ValueError("demonstrations are replayed as torque actions: env_config.control_mode must be 'torque'")
    env = LegibleReachEnv(env_config)
    lookahead = _Lookahead(env)
    dt, steps = env.dt, env_config.max_steps
    times = np.arange(steps + 2) * dt
    reference = within_headroom(demo, env_config, config.headroom)
    reference_q = reference.joints_at(times)
    reference_v = np.gradient(reference_q, dt, axis=0)
    obs, _ = env.reset(options={"scenario": demo.scenario, "qpos": reference_q[0]})
    lookahead.start(env)
    rows: dict[str, list] = {"observations": [], "actions": [], "rewards": [], "next_observations": [],
                             "terminated": []}
    action = np.zeros(6)
    eye = np.eye(6) * config.finite_difference
    worst, reached = 0.0, False
    recorded_tips = reference.tip_at(times[: steps + 1])
    for k in range(steps):
        target = np.concatenate([reference_q[k + 1], config.velocity_weight * reference_v[k + 1]])
        lookahead.capture(env)
        base = np.clip(action, -1.0, 1.0)
        for _ in range(1 + config.refinements):
            at_base = lookahead.ends_at(base, config.velocity_weight)
            jac = np.stack([(lookahead.ends_at(base + eye[j], config.velocity_weight) - at_base)
                            / config.finite_difference for j in range(6)], axis=1)
            step = np.linalg.solve(jac.T @ jac + config.damping * np.eye(6), jac.T @ (target - at_base))
            base = np.clip(base + step, -1.0, 1.0)
        action = base
        next_obs, reward, terminated, _truncated, info = env.step(action.astype(np.float32))
        rows["observations"].append(obs)
        rows["actions"].append(action.astype(np.float32))
        rows["rewards"].append(reward)
        rows["next_observations"].append(next_obs)
        rows["terminated"].append(terminated)
        worst = max(worst, float(np.linalg.norm(next_obs[12:15] - recorded_tips[k + 1])))
        reached |= bool(info["is_success"])
        obs = next_obs
        if terminated:
            break
    return DemoTransitions(np.asarray(rows["observations"], np.float32), np.asarray(rows["actions"], np.float32),
                           np.asarray(rows["rewards"], np.float32), np.asarray(rows["next_observations"], np.float32),
                           np.asarray(rows["terminated"], bool), np.array([worst]), np.array([reached]))


def within_headroom(demo: Demonstration, env_config: EnvConfig, headroom: float) -> Trajectory:
    """The demonstration's path (its final hold left off) as a Trajectory timed by toppra as
    fast as ``headroom`` x the env's limits allow."""
    moving = np.nonzero(np.abs(np.diff(demo.joints, axis=0)).max(axis=1) > 1e-6)[0]
    last = int(moving[-1]) + 2 if len(moving) else 2
    # Played five times too fast first, so that toppra always retimes it: the time-optimal law
    # within the headroom, as fast as the policy is free to move, not the recording's own pace.
    motion = trajectory_from_joints((demo.times[:last] - demo.times[0]) / 5, demo.joints[:last], demo.scenario,
                                    "expert")
    limits = env_config.limits or XARM6_LIMITS
    scaled = replace(limits, joint_speed=tuple(headroom * v for v in limits.joint_speed),
                     joint_acceleration=tuple(headroom * a for a in limits.joint_acceleration),
                     tool_speed=headroom * limits.tool_speed)
    return retime_to_limits(motion, scaled)


def demonstration_transitions(directory: str | Path, env_config: EnvConfig,
                              viewpoints: Iterable[str] | None = ("side", "top"),
                              config: TrackingConfig = TrackingConfig(), max_tracking_error: float = MAX_TRACKING_ERROR,
                              progress: bool = True) -> DemoTransitions:
    """Every demonstration in ``directory`` whose viewpoint is named in ``viewpoints`` (None:
    all), replayed by ``track_demonstration``; replays that strayed more than
    ``max_tracking_error`` (m) from the recorded tool-tip path are left out (and counted in
    ``tracking_error``/``reached``, which cover every replay). Raises ``DemoError`` for a missing or
    corrupt library and ``ValueError`` when no demonstration matches or none could be followed."""
    library = DemoLibrary.load(directory)
    wanted = None if viewpoints is None else set(viewpoints)
    demos = [demo for demo in library.all() if wanted is None or demo.scenario.viewpoint.label in wanted]
    if not demos:
        raise ValueError(f"no demonstrations in {directory} from the viewpoints {sorted(wanted or [])}")
    from robot.progress import track

    shown: Iterable[Demonstration] = track(demos, "replaying demonstrations", unit="demo") if progress else demos
    replays = [track_demonstration(demo, env_config, config) for demo in shown]
    kept = [r for r in replays if r.tracking_error[0] <= max_tracking_error]
    if not kept:
        raise ValueError(f"no demonstration in {directory} could be followed within {max_tracking_error} m")
    out = DemoTransitions.concatenate(kept)
    out.tracking_error = np.concatenate([r.tracking_error for r in replays])
    out.reached = np.concatenate([r.reached for r in replays])
    return out


def cached_demonstration_transitions(directory: str | Path, env_config: EnvConfig,
                                     viewpoints: Iterable[str] | None = ("side", "top"),
                                     config: TrackingConfig = TrackingConfig(), max_tracking_error: float = MAX_TRACKING_ERROR,
                                     cache_dir: str | Path | None = None) -> DemoTransitions:
    """``demonstration_transitions``, kept in ``cache_dir`` (default ``<runtime>/runtime/cache``,
    git-ignored) under a key of everything they depend on (the library's files, the env, the
    tracking settings), so that the seeds of one run kind replay the demonstrations once."""
    import hashlib
    import json

    from robot.files import atomic_write, jsonable
    from robot.paths import runtime_dir

    directory = Path(directory)
    views = None if viewpoints is None else sorted(viewpoints)
    digest = hashlib.sha256(json.dumps(jsonable({"env": asdict(env_config), "tracking": asdict(config),
                                                 "views": views, "max_error": max_tracking_error}),
                                       sort_keys=True).encode())
    for path in sorted(directory.glob("*.npz")) + [directory / "index.json"]:
        if path.exists():
            digest.update(path.name.encode() + path.read_bytes())
    cache = Path(cache_dir or runtime_dir() / "runtime" / "cache") / f"demo-transitions-{digest.hexdigest()[:16]}.npz"
    if cache.exists():
        with np.load(cache) as z:
            return DemoTransitions(*(z[name] for name in _FIELDS))
    out = demonstration_transitions(directory, env_config, viewpoints, config, max_tracking_error)
    # Seeds of one kind started together replay at once: each writes through its own temporary file.
    atomic_write(cache, lambda f: np.savez_compressed(f, **{name: getattr(out, name) for name in _FIELDS}))
    return out


_FIELDS = ("observations", "actions", "rewards", "next_observations", "terminated", "tracking_error", "reached")


class DemoMixReplayBuffer(ReplayBuffer):
    """A replay buffer that fills ``demo_fraction`` of every batch from demonstration
    transitions kept apart (``set_demonstrations``), the rest from the agent's own."""

    def __init__(self, *args, demo_fraction: float = 0.5, **kwargs):
        super().__init__(*args, **kwargs)
        if not 0.0 <= demo_fraction < 1.0:
            raise ValueError(f"demo_fraction must lie in [0, 1), got {demo_fraction}")
        self.demo_fraction = demo_fraction
        self.demos: ReplayBuffer | None = None

    def set_demonstrations(self, transitions: DemoTransitions) -> None:
        demos = ReplayBuffer(len(transitions), self.observation_space, self.action_space, self.device, n_envs=1,
                             handle_timeout_termination=False)
        for i in range(len(transitions)):
            demos.add(transitions.observations[i][None], transitions.next_observations[i][None],
                      transitions.actions[i][None], transitions.rewards[i:i + 1],
                      transitions.terminated[i:i + 1], [{}])
        self.demos = demos

    def sample(self, batch_size: int, env=None) -> ReplayBufferSamples:
        n_demo = int(round(self.demo_fraction * batch_size)) if self.demos is not None else 0
        own = super().sample(batch_size - n_demo, env)
        if n_demo == 0:
            return own
        assert self.demos is not None
        shown = self.demos.sample(n_demo, env)
        # Fields this version leaves as None (``discounts``) stay None.
        joined = [torch.cat([a, b]) if a is not None and b is not None else None for a, b in zip(own, shown, strict=True)]
        return ReplayBufferSamples(*joined)  # type: ignore[arg-type]


def show_demonstrations(model, directory: str | Path, env_config: EnvConfig, viewpoints: Iterable[str] | None) -> None:
    """Put the replayed library into ``model``'s ``DemoMixReplayBuffer`` and say what it holds."""
    shown = cached_demonstration_transitions(directory, env_config, viewpoints)
    model.replay_buffer.set_demonstrations(shown)
    followed = int(np.sum(shown.tracking_error <= MAX_TRACKING_ERROR))
    print(f"[sac] {len(shown)} transitions from {followed} of {len(shown.tracking_error)} demonstrations in "
          f"{directory} (tool tip within {100 * float(np.median(shown.tracking_error)):.2f} cm of the recording, "
          f"median); {model.replay_buffer.demo_fraction:.0%} of every batch", flush=True)
