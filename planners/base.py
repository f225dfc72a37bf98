"""The one interface every planner implements: ``plan(scenario) -> Trajectory``, and the one place
that holds every planner's motion to the real xArm6's limits.

``make_planner`` wraps each planner in ``WithinLimits``: a trajectory faster than the arm can
move (joint speed, joint acceleration or tool-tip speed, ``robot.limits.XARM6_LIMITS``) is retimed
on its own path with toppra (``robot.timing.retime_to_limits``), and its metadata says so
(``retimed``: False, or what was retimed and by how much). Today that catches the expert's
inverse-kinematics path on some scenes and the shipped SAC policy, trained on LegibleReach-v0.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

from planners.registry import PLANNER_NAMES, build
from robot.limits import XARM6_LIMITS, ArmLimits
from robot.scenario import Scenario
from robot.trajectory import Trajectory
from robot.viewpoint import Viewpoint

__all__ = ["PLANNER_NAMES", "Planner", "WithinLimits", "make_planner", "policy_of", "supports"]


@runtime_checkable
class Planner(Protocol):
    @property
    def name(self) -> str:
        """The planner's registry name (``planners.registry.PLANNER_NAMES``)."""

    def plan(self, scenario: Scenario) -> Trajectory:
        """A motion for ``scenario``, planned for the observer at ``scenario.viewpoint``.

        Closed-loop planners (expert replay, BC, SAC, RL-Mix) also accept ``on_step``, called
        with each simulated state as it happens (the viewer streams them)."""


def supports(planner: Any, viewpoint: Viewpoint) -> bool:
    """Whether ``planner`` plans for ``viewpoint``: a planner defined only for some viewpoints
    says so with its own ``supports(viewpoint)`` (RL-Mix: only the presets have an opposite to
    be told); every other planner plans for any viewpoint."""
    own = getattr(planner, "supports", None)
    return True if own is None else bool(own(viewpoint))


def policy_of(planner: Any) -> str:
    """The trained policy a learned planner runs (its ``policy_path``: SAC's policy.zip, BC's
    model folder), relative to the repository where it lies inside it; "" for a planner that is
    code alone (the expert's optimiser, the straight reach). Seeds of one planner share its name,
    so this is what tells their evaluations apart."""
    from pathlib import Path

    from robot.paths import shipped_root

    policy = getattr(planner, "policy_path", None)
    if policy is None:
        return ""
    path = Path(policy).resolve()
    try:
        return path.relative_to(shipped_root().resolve()).as_posix()
    except ValueError:
        return path.as_posix()


class WithinLimits:
    """A planner whose trajectories are retimed to ``limits`` where they exceed them.

    Everything but ``plan`` is the wrapped planner's (``supports``, ``env``, ``config``...).
    ``on_step`` receives the states of the trajectory *returned* (after any retiming), each as
    ``{"time", "joints", "tip"}``, once it is planned: what is streamed is what is kept."""

    def __init__(self, planner: Any, limits: ArmLimits = XARM6_LIMITS):
        self.planner = planner
        self.limits = limits

    @property
    def name(self) -> str:
        return self.planner.name

    def __getattr__(self, attribute: str) -> Any:
        if attribute == "planner":  # not yet set (copying, unpickling): never recurse
            raise AttributeError(attribute)
        return getattr(self.planner, attribute)

    def plan(self, scenario: Scenario, on_step: Callable[[dict], None] | None = None) -> Trajectory:
        from robot.timing import retime_to_limits

        trajectory = retime_to_limits(self.planner.plan(scenario), self.limits)
        if on_step is not None:
            t0 = trajectory.times[0]
            for t, joints, tip in zip(trajectory.times[1:], trajectory.joints[1:], trajectory.tip_positions[1:], strict=False):
                on_step({"time": float(t - t0), "joints": joints, "tip": tip})
        return trajectory

    def __repr__(self) -> str:
        return f"WithinLimits({self.planner!r})"


def make_planner(name: str, limits: ArmLimits | None = XARM6_LIMITS, **kwargs: Any) -> Planner:
    """Build a shipped planner by name (``planners.registry.PLANNER_NAMES``), its trajectories
    held to ``limits`` (the xArm6's by default; None: the planner's raw motion)."""
    planner = build(name, **kwargs)
    return planner if limits is None else WithinLimits(planner, limits)
