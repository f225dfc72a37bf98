"""The straight-line reach: the illegible baseline every legible planner must beat."""

from __future__ import annotations

from pathlib import Path

from robot.kinematics import InverseKinematics, straight_reach
from robot.scenario import Scenario
from robot.trajectory import Trajectory


class StraightPlanner:
    name = "straight"

    @classmethod
    def artefacts(cls) -> tuple[Path, ...]:
        """None: the straight reach is pure code."""
        return ()

    def __init__(self, duration: float = 4.0):
        self.duration = duration
        self._ik = InverseKinematics()

    def plan(self, scenario: Scenario) -> Trajectory:
        return straight_reach(scenario, duration=self.duration, ik=self._ik)
