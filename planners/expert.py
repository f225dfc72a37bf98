"""The legible expert: an optimisation-based, viewpoint-aware legible planner that stands in for
the paper's hand-guided demonstrations (Sec. III.B), and the planner that replays its recorded
demonstrations in simulation (the study's Expert condition).

The optimiser shapes the tool-tip path as a quintic Bezier curve from the start pose's tool tip
to the goal. Its first and last control points are fixed (start, goal); the fifth sits straight
above the goal, so the tool comes down onto the object; the three in between are free, each an
offset from its place on the straight line. The curve parameter follows minimum-jerk timing
(starts and ends at rest), then the optimiser (scipy L-BFGS-B, seeded restarts) maximises

    Legibility(path seen from the viewpoint)                        (Dragan, robot.legibility)
    - deviation_weight * mean |path(t) - straight path(t)|^2          (stay predictable-ish)
    - effort_weight * (mean |velocity|^2 - straight's)               (Dragan's sum-of-velocities cost)
    - length_weight * (length - straight length)                     (off by default)
    - clearance_weight * mean(max(0, clearance - z)^2)              (keep the tool above the table)
    - distraction_weight * mean(max(0, radius - d_distract)^2)      (the paper's beta_1 region, projected)

with each offset bounded by ``max_offset`` (the trust region of Dragan & Srinivasa's functional
gradient method). Because the legibility is computed in the observer's projected plane, motion
along the viewing direction earns nothing and only costs: seen from the side the path rises over
the distraction, seen from the top it swings around it in the table plane - the behaviour the
paper reports (Sec. IV.A.3). The Cartesian path then goes through damped-least-squares IK on the
MuJoCo model (tool pointing down, joint limits respected) at the recording rate (250 Hz).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize
from scipy.special import comb

from robot.env import EnvConfig, LegibleReachEnv
from robot.kinematics import InverseKinematics, minimum_jerk, trajectory_from_joints
from robot.legibility import LegibilityConfig, goal_probabilities, time_weighted_mean
from robot.model import START_QPOS, forward_kinematics
from robot.rollout import rollout
from robot.scenario import Scenario
from robot.trajectory import Trajectory

BEZIER_DEGREE = 5
FREE_CONTROL_POINTS = 3  # P1..P3; P0 = start, P4 = above the goal, P5 = goal


@dataclass(frozen=True)
class ExpertConfig:
    """Settings of the legible optimiser (all lengths in metres, times in seconds)."""

    motion_duration: float = 3.0  # the reach itself
    hold_duration: float = 1.0  # then the arm rests on the goal (motion + hold = the 4 s episode)
    record_rate: float = 250.0  # Hz, the rate the paper's recordings were made at
    optimise_samples: int = 76  # samples of the timed path the objective sees (25 Hz over 3 s)
    timing: str = "parameter"  # minimum-jerk in the curve parameter, or "arc-length"
    effort_weight: float = 0.25  # per (m/s)^2 of extra mean squared speed (Dragan's sum-of-velocities cost)
    arc_samples: int = 200  # dense samples of the curve for the arc-length timing
    max_offset: float = 0.25  # trust region: bound on each control-point offset, per axis
    approach_height: float = 0.08  # the fifth control point sits this far above the goal
    deviation_weight: float = 0.3  # per m^2 of mean squared deviation from the straight path
    length_weight: float = 0.0  # per metre of extra path length
    # The paper's reward keeps the tool out of a region of radius beta_1 = 0.1 m around the
    # distraction in the observer's projected plane (Eq. 1); the expert honours the same region.
    distraction_radius: float = 0.1
    distraction_weight: float = 100.0  # per m^2 of mean squared intrusion
    table_clearance: float = 0.03  # tool tip at least this high while not above the goal
    approach_radius: float = 0.05  # horizontal distance from the goal within which it may descend
    clearance_weight: float = 1000.0
    rationality: float = LegibilityConfig.rationality  # the modelled observer's beta (1/m)
    restarts: int = 2  # seeded random starts besides the straight path
    restart_scale: float = 0.08  # spread of the random starts
    max_iterations: int = 200
    ik_tolerance: float = 0.005  # largest tool-tip error the IK may leave
    shrink_on_ik_failure: float = 0.7  # trust region factor when the path is out of reach
    ik_retries: int = 3
    seed: int = 0

    def __post_init__(self) -> None:
        if self.motion_duration <= 0 or self.hold_duration < 0:
            raise ValueError("motion_duration must be positive and hold_duration non-negative")
        if self.record_rate <= 0 or self.optimise_samples < 10:
            raise ValueError("record_rate must be positive and optimise_samples at least 10")
        if self.timing not in ("parameter", "arc-length"):
            raise ValueError(f"timing must be 'parameter' or 'arc-length', got {self.timing!r}")
        if self.max_offset <= 0:
            raise ValueError(f"max_offset (the trust region) must be positive, got {self.max_offset}")

    @property
    def duration(self) -> float:
        return self.motion_duration + self.hold_duration


@dataclass
class ExpertPlan:
    """One optimisation's result: the timed tool-tip path and what the optimiser saw."""

    scenario: Scenario
    times: np.ndarray  # (T,) at the record rate, motion then hold
    path: np.ndarray  # (T, 3) tool-tip positions
    control_points: np.ndarray  # (6, 3)
    legibility: float  # of the optimised path, in the scenario's viewpoint (objective's samples)
    straight_legibility: float
    objective: float
    seconds: float  # wall-clock time of the optimisation
    info: dict[str, Any] = field(default_factory=dict)


def bernstein(u: np.ndarray, degree: int = BEZIER_DEGREE) -> np.ndarray:
    """(len(u), degree + 1) Bernstein basis."""
    u = np.asarray(u, float)[:, None]
    k = np.arange(degree + 1)[None, :]
    return comb(degree, k) * u**k * (1 - u) ** (degree - k)


class LegibleOptimizer:
    """Viewpoint-aware legible path optimisation followed by IK: ``optimise`` gives the Cartesian
    plan, ``demonstration`` the joint-space recording at 250 Hz, ``plan`` a kinematic Trajectory."""

    name = "expert-optimizer"

    def __init__(self, config: ExpertConfig = ExpertConfig(), ik: InverseKinematics | None = None):
        self.config = config
        self.ik = ik or InverseKinematics()
        self.start_tip, self.tool_quat = forward_kinematics(self.ik.model, self.ik.data, START_QPOS)
        # The objective sees the curve on a dense grid, re-timed by arc length (below), so the
        # optimiser shapes the path and never its speed profile.
        self._dense = bernstein(np.linspace(0.0, 1.0, config.arc_samples))
        self._progress = minimum_jerk(np.linspace(0.0, 1.0, config.optimise_samples))
        self._times = np.linspace(0.0, config.motion_duration, config.optimise_samples)

    # ------------------------------------------------------------------ geometry
    def _base_controls(self, scenario: Scenario) -> np.ndarray:
        goal = np.asarray(scenario.goal)
        above = goal + np.array([0.0, 0.0, self.config.approach_height])
        s = np.arange(1, FREE_CONTROL_POINTS + 1) / (FREE_CONTROL_POINTS + 1)
        middle = self.start_tip + s[:, None] * (above - self.start_tip)
        return np.vstack([self.start_tip, middle, above, goal])

    def _path(self, controls: np.ndarray, progress: np.ndarray | None = None) -> np.ndarray:
        """The curve timed so that the travelled arc length follows minimum-jerk progress."""
        progress = self._progress if progress is None else progress
        if self.config.timing == "parameter":
            return bernstein(progress) @ controls
        dense = self._dense @ controls
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
        progress = self._progress if progress is None else progress
        target = progress * arc[-1]
        return np.column_stack([np.interp(target, arc, dense[:, j]) for j in range(3)])

    @staticmethod
    def _controls(base: np.ndarray, theta: np.ndarray) -> np.ndarray:
        controls = base.copy()
        controls[1:1 + FREE_CONTROL_POINTS] += theta.reshape(FREE_CONTROL_POINTS, 3)
        return controls

    def _terms(self, path: np.ndarray, straight: np.ndarray, scenario: Scenario) -> dict[str, float]:
        cfg, view = self.config, scenario.viewpoint
        projected = view.project(path)
        goals = view.project(np.array([scenario.goal, scenario.distraction]))
        # the one Dragan observer (robot.legibility), on the objective's time grid
        legibility = time_weighted_mean(goal_probabilities(projected, goals, cfg.rationality)[:, 0], self._times)
        speed2 = float(np.mean(np.sum(np.diff(path, axis=0) ** 2, axis=1))) / np.diff(self._times)[0] ** 2
        straight_speed2 = float(np.mean(np.sum(np.diff(straight, axis=0) ** 2, axis=1))) / np.diff(self._times)[0] ** 2
        deviation = float(np.mean(np.sum((path - straight) ** 2, axis=1)))
        length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
        straight_length = float(np.sum(np.linalg.norm(np.diff(straight, axis=0), axis=1)))
        horizontal = np.linalg.norm(path[:, :2] - np.asarray(scenario.goal)[:2], axis=1)
        below = np.where(horizontal > cfg.approach_radius, np.maximum(0.0, cfg.table_clearance - path[:, 2]), 0.0)
        intrusion = np.maximum(0.0, cfg.distraction_radius - np.linalg.norm(projected - goals[1], axis=1))
        return {"legibility": legibility, "deviation": deviation, "extra_length": length - straight_length,
                "extra_effort": speed2 - straight_speed2,
                "clearance": float(np.mean(below**2)), "intrusion": float(np.mean(intrusion**2))}

    def _objective(self, terms: dict[str, float]) -> float:
        cfg = self.config
        return (-terms["legibility"] + cfg.deviation_weight * terms["deviation"]
                + cfg.length_weight * terms["extra_length"]
                + cfg.effort_weight * terms["extra_effort"] + cfg.clearance_weight * terms["clearance"]
                + cfg.distraction_weight * terms["intrusion"])

    # ------------------------------------------------------------------ optimisation
    def optimise(self, scenario: Scenario, seed: int | None = None) -> ExpertPlan:
        """Maximise the viewpoint-projected legibility of the tool-tip path for ``scenario``."""
        cfg = self.config
        seed = cfg.seed if seed is None else seed
        started = time.perf_counter()
        max_offset = cfg.max_offset
        for attempt in range(cfg.ik_retries + 1):
            plan = self._optimise_once(scenario, seed, max_offset)
            joints, error = self._solve_ik(plan.path)
            plan.info.update(ik_error=error, max_offset=max_offset, attempts=attempt + 1)
            if error <= cfg.ik_tolerance:
                break
            max_offset *= cfg.shrink_on_ik_failure
        plan.info["joints"] = joints
        plan.seconds = time.perf_counter() - started
        return plan

    def _optimise_once(self, scenario: Scenario, seed: int, max_offset: float) -> ExpertPlan:
        cfg = self.config
        base = self._base_controls(scenario)
        straight = self._path(base)

        def f(theta: np.ndarray) -> float:
            return self._objective(self._terms(self._path(self._controls(base, theta)), straight, scenario))

        rng = np.random.default_rng(seed)
        n = 3 * FREE_CONTROL_POINTS
        starts = [np.zeros(n)] + [np.clip(rng.normal(0.0, cfg.restart_scale, n), -max_offset, max_offset)
                                  for _ in range(cfg.restarts)]
        bounds = [(-max_offset, max_offset)] * n
        best = None
        for x0 in starts:
            result = minimize(f, x0, method="L-BFGS-B", bounds=bounds, options={"maxiter": cfg.max_iterations})
            if best is None or result.fun < best.fun - 1e-9:
                best = result
        assert best is not None, "no optimiser start"  # starts always holds the straight reach's
        controls = self._controls(base, best.x)
        terms = self._terms(self._path(controls), straight, scenario)
        straight_terms = self._terms(straight, straight, scenario)
        times, path = self._timed_path(controls)
        return ExpertPlan(scenario, times, path, controls, terms["legibility"], straight_terms["legibility"],
                          float(best.fun), 0.0, {"terms": terms, "iterations": int(best.nit)})

    def _timed_path(self, controls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        n = int(round(cfg.duration * cfg.record_rate)) + 1
        times = np.arange(n) / cfg.record_rate
        progress = minimum_jerk(np.clip(times / cfg.motion_duration, 0.0, 1.0))
        return times, self._path(controls, progress)

    def _solve_ik(self, path: np.ndarray) -> tuple[np.ndarray, float]:
        joints = self.ik.follow(path, self.tool_quat, START_QPOS)
        joints[0] = START_QPOS
        tips = np.array([forward_kinematics(self.ik.model, self.ik.data, q)[0] for q in joints])
        return joints, float(np.max(np.linalg.norm(tips - path, axis=1)))

    # ------------------------------------------------------------------ outputs
    def demonstration(self, scenario: Scenario, seed: int | None = None):
        """A recording (timestamps + joint angles at the record rate) of the optimised motion."""
        from planners.demos import Demonstration

        plan = self.optimise(scenario, seed)
        return Demonstration(plan.times, plan.info["joints"], scenario, source="optimizer",
                             info={"legibility": plan.legibility, "straight_legibility": plan.straight_legibility,
                                   "ik_error": plan.info["ik_error"], "optimise_seconds": plan.seconds,
                                   "seed": self.config.seed if seed is None else seed})

    def plan(self, scenario: Scenario) -> Trajectory:
        """The optimised motion as a kinematic trajectory (no dynamics)."""
        plan = self.optimise(scenario)
        return trajectory_from_joints(plan.times, plan.info["joints"], scenario, self.name, self.ik.model,
                                      metadata={"legibility_optimised": plan.legibility,
                                                "optimise_seconds": plan.seconds})


@dataclass(frozen=True)
class ReplayConfig:
    """How a recorded demonstration is replayed with the env's position servos."""

    lead: float = 0.04  # s: command the recording this far ahead, to make up for the servo lag
    stop_on_success: bool = False
    match_tolerance: float = 1e-4  # m: how close a demo's objects must be to the scenario's


class ExpertReplayPlanner:
    """The Expert condition: replays the demonstration recorded for the scenario in simulation
    (position control). A scenario no demonstration was recorded for, or any scenario when the
    optimiser's settings differ from the defaults the recordings were made with, is planned by
    the optimiser first; the trajectory's metadata says which (``demo_source``)."""

    name = "expert"

    @classmethod
    def artefacts(cls) -> tuple[Path, ...]:
        """The recorded demonstrations it replays (``legible demos``)."""
        from planners.demos import DEFAULT_DEMOS_DIR

        return (DEFAULT_DEMOS_DIR,)

    def __init__(self, demos_dir: str | Path | None = None, config: ReplayConfig = ReplayConfig(),
                 expert: ExpertConfig = ExpertConfig(), env_config: EnvConfig | None = None,
                 require_demos: bool = False, **expert_overrides: Any):
        from planners.demos import DEFAULT_DEMOS_DIR, DemoLibrary

        self.config = config
        self.expert_config = replace(expert, **expert_overrides)
        default = ExpertConfig()
        # What differs from the optimiser that made the recordings (recorded in each motion's metadata).
        self.expert_options = {k: v for k, v in asdict(self.expert_config).items() if getattr(default, k) != v}
        self.demos_dir = Path(demos_dir) if demos_dir is not None else DEFAULT_DEMOS_DIR
        self.library = DemoLibrary.load(self.demos_dir, missing_ok=not require_demos)
        self.env = LegibleReachEnv(replace(env_config or EnvConfig(), control_mode="position"))
        self._optimizer: LegibleOptimizer | None = None

    @property
    def optimizer(self) -> LegibleOptimizer:
        if self._optimizer is None:
            self._optimizer = LegibleOptimizer(self.expert_config)
        return self._optimizer

    def demonstration_for(self, scenario: Scenario):
        # The recordings were made by the default optimiser: an expert with other settings (a
        # study's planner_options, say) plans every scenario itself.
        demo = self.library.find(scenario, self.config.match_tolerance) if not self.expert_options else None
        if demo is not None:
            return demo, "recorded"
        return self.optimizer.demonstration(scenario), "optimized-on-demand"

    def replay(self, demo, scenario: Scenario, metadata: dict | None = None, on_step=None) -> Trajectory:
        lead, dt = self.config.lead, self.env.dt

        def policy(_obs: np.ndarray, step: int) -> np.ndarray:
            return demo.joints_at((step + 1) * dt + lead)

        return rollout(self.env, policy, scenario, self.name, stop_on_success=self.config.stop_on_success,
                       metadata=metadata, on_step=on_step)

    def plan(self, scenario: Scenario, on_step=None) -> Trajectory:
        demo, source = self.demonstration_for(scenario)
        meta: dict[str, Any] = {"demo_source": source, "demo_name": demo.name, "demo_origin": demo.source}
        if self.expert_options:
            meta["expert_options"] = dict(self.expert_options)
        if source != "recorded":
            meta["note"] = "no recorded demonstration matches this scenario; planned one with the optimizer and replayed it"
        return self.replay(demo, scenario, meta, on_step=on_step)
