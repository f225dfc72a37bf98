"""The Trajectory contract that clips, the viewer, the metrics and the study all consume.

Saved as ``NAME.npz`` (arrays) beside ``NAME.json`` (scenario, planner, success, extra
metadata); exported as a tidy CSV with one row per time step.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robot.files import atomic_write, jsonable
from robot.scenario import Scenario

# A motion reaches its goal when the tool tip comes this close to it (3D): the env's
# ``is_success`` (``robot.env.EnvConfig``), a trajectory's ``success``, its first arrival. The
# paper's code counted 10 cm; the env and the evaluation report that too.
SUCCESS_TOLERANCE = 0.02  # m
PAPER_SUCCESS_TOLERANCE = 0.1  # m

CSV_COLUMNS = (
    ["time"]
    + [f"joint{i}" for i in range(1, 7)]
    + ["tip_x", "tip_y", "tip_z", "tip_qw", "tip_qx", "tip_qy", "tip_qz"]
    + ["goal_x", "goal_y", "goal_z", "distraction_x", "distraction_y", "distraction_z"]
    + ["viewpoint", "planner"]
)


@dataclass
class Trajectory:
    times: np.ndarray  # (T,) seconds from the start of the motion
    joints: np.ndarray  # (T, 6) radians
    tip_positions: np.ndarray  # (T, 3) metres, base frame
    tip_orientations: np.ndarray  # (T, 4) unit quaternions (w, x, y, z)
    scenario: Scenario
    planner: str
    success: bool
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, dtype=float)
        self.joints = np.asarray(self.joints, dtype=float)
        self.tip_positions = np.asarray(self.tip_positions, dtype=float)
        self.tip_orientations = np.asarray(self.tip_orientations, dtype=float)
        n = len(self.times)
        if n < 2:
            raise ValueError("a trajectory needs at least two time steps")
        expected = {"joints": (n, 6), "tip_positions": (n, 3), "tip_orientations": (n, 4)}
        for name, shape in expected.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f"trajectory {name} has shape {getattr(self, name).shape}, expected {shape}")
        if np.any(np.diff(self.times) <= 0):
            raise ValueError("trajectory times must increase strictly")
        for name in ("times", "joints", "tip_positions", "tip_orientations"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"trajectory {name} contains NaN or infinite values")

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    def __len__(self) -> int:
        return len(self.times)

    def joints_at(self, t: np.ndarray | float) -> np.ndarray:
        """Joint angles linearly interpolated at times ``t`` (clamped to the motion)."""
        t = np.clip(np.asarray(t, dtype=float), self.times[0], self.times[-1])
        return np.stack([np.interp(t, self.times, self.joints[:, j]) for j in range(6)], axis=-1)

    def tip_at(self, t: np.ndarray | float) -> np.ndarray:
        """Tool-tip positions linearly interpolated at times ``t`` (clamped to the motion)."""
        t = np.clip(np.asarray(t, dtype=float), self.times[0], self.times[-1])
        return np.stack([np.interp(t, self.times, self.tip_positions[:, j]) for j in range(3)], axis=-1)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> Path:
        """Write ``path`` (.npz) and its .json sidecar atomically; returns the .npz path."""
        path = Path(path).with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "format": "legible-trajectory/1",
            "scenario": self.scenario.to_dict(),
            "planner": self.planner,
            "success": bool(self.success),
            "duration": self.duration,
            "steps": len(self),
            "metadata": jsonable(self.metadata),
        }
        atomic_write(path, lambda f: np.savez_compressed(
            f, times=self.times, joints=self.joints,
            tip_positions=self.tip_positions, tip_orientations=self.tip_orientations))
        atomic_write(path.with_suffix(".json"), lambda f: f.write(json.dumps(meta, indent=2).encode()))
        return path

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        path = Path(path).with_suffix(".npz")
        sidecar = path.with_suffix(".json")
        for needed in (path, sidecar):
            if not needed.exists():
                raise FileNotFoundError(f"trajectory file {needed} is missing (a trajectory is NAME.npz + NAME.json)")
        try:
            meta = json.loads(sidecar.read_text())
            with np.load(path) as arrays:
                fields = {k: arrays[k] for k in ("times", "joints", "tip_positions", "tip_orientations")}
        except (ValueError, KeyError, OSError) as err:
            raise ValueError(f"trajectory {path} is corrupt or not in the legible format: {err}") from err
        return cls(
            **fields,
            scenario=Scenario.from_dict(meta["scenario"]),
            planner=meta["planner"],
            success=bool(meta["success"]),
            metadata=meta.get("metadata", {}),
        )

    def csv_rows(self) -> list[list[Any]]:
        g, d = self.scenario.goal, self.scenario.distraction
        label = self.scenario.viewpoint.label
        return [
            [float(self.times[i]), *map(float, self.joints[i]), *map(float, self.tip_positions[i]),
             *map(float, self.tip_orientations[i]), *g, *d, label, self.planner]
            for i in range(len(self))
        ]

    def to_csv(self, path: str | Path) -> Path:
        """Tidy CSV: one row per time step."""
        path = Path(path)

        def write(f) -> None:
            import io

            text = io.StringIO()
            writer = csv.writer(text)
            writer.writerow(CSV_COLUMNS)
            writer.writerows(self.csv_rows())
            f.write(text.getvalue().encode())

        atomic_write(path, write)
        return path


def first_arrival(trajectory: Trajectory, tolerance: float = SUCCESS_TOLERANCE) -> int | None:
    """Index of the first sample with the tool tip within ``tolerance`` of the goal (3D; None if
    it never arrives)."""
    distance = np.linalg.norm(trajectory.tip_positions - np.asarray(trajectory.scenario.goal), axis=1)
    hits = np.flatnonzero(distance <= tolerance)
    return int(hits[0]) if len(hits) else None
