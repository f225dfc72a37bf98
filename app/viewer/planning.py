"""Planners for the viewer: which exist, loading them without letting one that fails (an
untrained policy, a module still being written) take the viewer down, and planning with the
states streamed as they are simulated.

Streaming: a planner whose ``plan`` accepts an ``on_step`` keyword (the learned planners, which
forward it to ``robot.rollout.rollout``) reports each state as the simulation produces it. A
planner without it (the straight reach, an optimizer) plans first, and its states are then
streamed one by one at the motion's own pace.
"""

from __future__ import annotations

import inspect
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from planners.base import PLANNER_NAMES, Planner, make_planner
from robot.scenario import Scenario
from robot.trajectory import Trajectory

OnState = Callable[[float, np.ndarray, np.ndarray], None]  # (time s, joints (6,), tool tip (3,))


def available_planners() -> list[str]:
    """The planner names the registry knows, the working baseline first."""
    return list(dict.fromkeys(["straight", *PLANNER_NAMES]))


class PlannerLoadError(RuntimeError):
    def __init__(self, name: str, error: BaseException):
        self.name = name
        self.summary = f"{type(error).__name__}: {error}"
        self.details = "".join(traceback.format_exception(type(error), error, error.__traceback__, limit=4))
        super().__init__(f"planner {name!r} could not be loaded: {self.summary}")


class PlannerBank:
    """Loads each planner once; remembers what failed and why."""

    def __init__(self, factory: Callable[[str], Planner] = make_planner):
        self._factory = factory
        self._planners: dict[str, Planner] = {}
        self.errors: dict[str, PlannerLoadError] = {}
        self._lock = threading.Lock()

    def get(self, name: str) -> Planner:
        with self._lock:
            if name in self._planners:
                return self._planners[name]
            try:
                planner = self._factory(name)
            except Exception as err:  # a broken planner must never crash the viewer
                self.errors[name] = PlannerLoadError(name, err)
                raise self.errors[name] from err
            self.errors.pop(name, None)
            self._planners[name] = planner
            return planner

    def status(self, name: str) -> str:
        if name in self._planners:
            return "loaded"
        if name in self.errors:
            return self.errors[name].summary
        return "not loaded yet"

    def probe(self, names: list[str], stopping: threading.Event | None = None) -> None:
        """Load each planner in turn (so that the menu can say which ones work), until ``stopping``."""
        for name in names:
            if stopping is not None and stopping.is_set():
                return
            try:
                self.get(name)
            except PlannerLoadError:
                pass


def accepts_on_step(planner: Planner) -> bool:
    try:
        return "on_step" in inspect.signature(planner.plan).parameters
    except (TypeError, ValueError):
        return False


@dataclass
class Pacer:
    """Holds each streamed state back until its simulated time has come (at ``speed``)."""

    speed: float | None = 1.0  # None: as fast as they come
    cancel: threading.Event | None = None

    def __post_init__(self) -> None:
        self._start = time.perf_counter()

    def wait_for(self, sim_time: float) -> None:
        if not self.speed:
            return
        delay = self._start + sim_time / self.speed - time.perf_counter()
        if delay > 0:
            if self.cancel is not None:
                self.cancel.wait(delay)
            else:
                time.sleep(delay)


class PlanningCancelled(Exception):
    pass


def plan_streaming(planner: Planner, scenario: Scenario, on_state: OnState, pacer: Pacer | None = None) -> Trajectory:
    """Plan ``scenario``, calling ``on_state`` for every state in order; returns the trajectory."""
    pacer = pacer or Pacer(None)

    def emit(t: float, joints: np.ndarray, tip: np.ndarray) -> None:
        if pacer.cancel is not None and pacer.cancel.is_set():
            raise PlanningCancelled()
        pacer.wait_for(t)
        on_state(t, np.asarray(joints, float), np.asarray(tip, float))

    if accepts_on_step(planner):
        import mujoco

        from robot.model import START_QPOS, forward_kinematics, load_model  # the rollout's start state

        model = load_model()
        tip0, _ = forward_kinematics(model, mujoco.MjData(model), START_QPOS)
        emit(0.0, START_QPOS, tip0)
        # accepts_on_step checked it; the Planner protocol itself has no on_step
        trajectory = cast(Any, planner).plan(
            scenario, on_step=lambda info: emit(float(info["time"]), info["joints"], info["tip"]))
        return trajectory
    trajectory = planner.plan(scenario)
    t0 = trajectory.times[0]
    for t, joints, tip in zip(trajectory.times, trajectory.joints, trajectory.tip_positions, strict=False):
        emit(float(t - t0), joints, tip)
    return trajectory
