"""Demonstrations: the recording format, the shipped library in ``data/demos/``, generating it
with the legible optimiser, and importing real recordings from CSV.

Recording format (one ``.npz`` per demonstration, compressed):

    format    "legible-demo/1"
    times     (T,) float64, seconds from the start, strictly increasing (250 Hz when generated)
    joints    (T, 6) float32, joint1..joint6 in radians
    scenario  JSON text of the Scenario (goal, distraction, viewpoint, seed)
    source    "optimizer" or "imported:<file name>"
    info      JSON text (legibility, IK error, ...)

``index.json`` beside them lists every file with its scenario, so a planner can find the demo for
a scenario without opening all of them.

CSV import format (one recording per file, one row per sample, a header row):

    time, joint1, ..., joint6, goal_x, goal_y, goal_z, distraction_x, distraction_y, distraction_z, viewpoint

time in seconds (strictly increasing), joints in radians (``--degrees`` for degrees), positions in
metres in the robot base frame (table top at z = 0), viewpoint ``side``, ``top`` or
``"AZ,EL[,DIST]"`` (quoted, degrees and metres). The scenario columns must be the same in every
row. Extra columns are ignored.
"""

from __future__ import annotations

import csv
import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robot.files import atomic_write, jsonable
from robot.model import JOINT_NAMES, joint_limits, load_model
from robot.paths import shipped
from robot.scenario import Scenario
from robot.viewpoint import Viewpoint

FORMAT = "legible-demo/1"
DEFAULT_DEMOS_DIR = shipped("data", "demos")
INDEX_NAME = "index.json"
REGENERATE_HINT = "regenerate them with `legible demos` (or import recordings with `legible import-demos FILE.csv`)"

CSV_COLUMNS = (["time", *JOINT_NAMES, "goal_x", "goal_y", "goal_z",
                "distraction_x", "distraction_y", "distraction_z", "viewpoint"])
SCENARIO_COLUMNS = CSV_COLUMNS[7:13]
MIN_SAMPLES = 10


class DemoError(ValueError):
    """A demonstration file or library that cannot be used; the message says why and what to do."""


@dataclass
class Demonstration:
    times: np.ndarray
    joints: np.ndarray
    scenario: Scenario
    source: str = "optimizer"
    info: dict[str, Any] = field(default_factory=dict)
    name: str = ""

    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, dtype=float)
        self.joints = np.asarray(self.joints, dtype=float)
        if self.times.ndim != 1 or self.joints.shape != (len(self.times), 6):
            raise DemoError(f"a demonstration needs times (T,) and joints (T, 6); got {self.times.shape} and {self.joints.shape}")
        if len(self.times) < MIN_SAMPLES:
            raise DemoError(f"a demonstration needs at least {MIN_SAMPLES} samples, got {len(self.times)}")
        if not (np.all(np.isfinite(self.times)) and np.all(np.isfinite(self.joints))):
            raise DemoError("demonstration contains NaN or infinite values")
        if np.any(np.diff(self.times) <= 0):
            raise DemoError("demonstration times must increase strictly")

    @property
    def rate(self) -> float:
        return float((len(self.times) - 1) / (self.times[-1] - self.times[0]))

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    def joints_at(self, t: float | np.ndarray) -> np.ndarray:
        t = np.clip(np.asarray(t, float) + self.times[0], self.times[0], self.times[-1])
        return np.stack([np.interp(t, self.times, self.joints[:, j]) for j in range(6)], axis=-1)

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        path = Path(path).with_suffix(".npz")
        atomic_write(path, lambda f: np.savez_compressed(
            f, format=np.array(FORMAT), times=self.times, joints=self.joints.astype(np.float32),
            scenario=np.array(self.scenario.to_json()), source=np.array(self.source),
            info=np.array(json.dumps(jsonable(self.info)))))
        return path

    @classmethod
    def load(cls, path: str | Path) -> Demonstration:
        path = Path(path)
        if not path.exists():
            raise DemoError(f"demonstration file {path} is missing; {REGENERATE_HINT}")
        try:
            with np.load(path, allow_pickle=False) as z:
                if str(z["format"]) != FORMAT:
                    raise DemoError(f"{path} is in format {str(z['format'])!r}, expected {FORMAT!r}")
                demo = cls(z["times"], z["joints"], Scenario.from_json(str(z["scenario"])), str(z["source"]),
                           json.loads(str(z["info"])), name=path.stem)
        except DemoError:
            raise
        except (OSError, ValueError, KeyError, json.JSONDecodeError) as err:
            raise DemoError(f"demonstration file {path} is corrupt or not a legible demo ({err}); {REGENERATE_HINT}") from err
        return demo


def scenarios_match(a: Scenario, b: Scenario, tolerance: float = 1e-4) -> bool:
    return (np.allclose(a.goal, b.goal, atol=tolerance) and np.allclose(a.distraction, b.distraction, atol=tolerance)
            and a.viewpoint == b.viewpoint)


class DemoLibrary:
    """The demonstrations in a folder, with their index."""

    def __init__(self, directory: Path, entries: list[dict[str, Any]]):
        self.directory = directory
        self.entries = entries
        self._cache: dict[str, Demonstration] = {}

    def __len__(self) -> int:
        return len(self.entries)

    @classmethod
    def load(cls, directory: str | Path = DEFAULT_DEMOS_DIR, missing_ok: bool = False) -> DemoLibrary:
        directory = Path(directory)
        index = directory / INDEX_NAME
        if not index.exists():
            if missing_ok:
                return cls(directory, [])
            raise DemoError(f"no demonstrations in {directory} ({INDEX_NAME} is missing); {REGENERATE_HINT}")
        try:
            entries = json.loads(index.read_text())["demos"]
            for entry in entries:
                entry["scenario_obj"] = Scenario.from_dict(entry["scenario"])
        except (ValueError, KeyError, TypeError) as err:
            raise DemoError(f"{index} is corrupt ({err}); {REGENERATE_HINT}") from err
        missing = [e["file"] for e in entries if not (directory / e["file"]).exists()]
        if missing:
            raise DemoError(f"{len(missing)} demonstration file(s) listed in {index} are missing "
                            f"(first: {missing[0]}); {REGENERATE_HINT}")
        return cls(directory, entries)

    def get(self, i: int) -> Demonstration:
        entry = self.entries[i]
        if entry["file"] not in self._cache:
            demo = Demonstration.load(self.directory / entry["file"])
            digest = entry.get("sha256")
            if digest and _sha256(self.directory / entry["file"]) != digest:
                raise DemoError(f"demonstration {entry['file']} does not match its checksum in {INDEX_NAME} "
                                f"(changed or corrupt); {REGENERATE_HINT}")
            self._cache[entry["file"]] = demo
        return self._cache[entry["file"]]

    def all(self) -> list[Demonstration]:
        return [self.get(i) for i in range(len(self))]

    def find(self, scenario: Scenario, tolerance: float = 1e-4) -> Demonstration | None:
        for i, entry in enumerate(self.entries):
            if scenarios_match(entry["scenario_obj"], scenario, tolerance):
                return self.get(i)
        return None


def write_index(directory: Path, demos: Sequence[tuple[str, Demonstration]],
                recipe: dict[str, Any] | None = None) -> Path:
    """Index the demo files in ``directory`` (replacing the index); ``recipe``: how the set was
    made (``planners.demo_set.DemoSetConfig``), kept in the index as it is."""
    entries = [{"file": file, "scenario": demo.scenario.to_dict(), "source": demo.source,
                "samples": len(demo.times), "rate_hz": round(demo.rate, 3), "sha256": _sha256(directory / file)}
               for file, demo in demos]
    path = directory / INDEX_NAME
    index = {"format": FORMAT, **({"recipe": jsonable(recipe)} if recipe else {}), "demos": entries}
    atomic_write(path, lambda f: f.write(json.dumps(index, indent=1).encode()))
    return path


def add_to_index(directory: Path, new: Sequence[tuple[str, Demonstration]]) -> Path:
    """Add (or replace, by file name) demos in an existing index."""
    existing: list[tuple[str, Demonstration]] = []
    recipe = None
    if (directory / INDEX_NAME).exists():
        library = DemoLibrary.load(directory)
        names = {file for file, _ in new}
        existing = [(e["file"], library.get(i)) for i, e in enumerate(library.entries) if e["file"] not in names]
        recipe = json.loads((directory / INDEX_NAME).read_text()).get("recipe")
    return write_index(directory, [*existing, *new], recipe)


# ---------------------------------------------------------------------- CSV import
def read_recording_csv(path: str | Path, degrees: bool = False) -> Demonstration:
    """Read one real recording in the CSV format of this module's docstring."""
    path = Path(path)
    if not path.exists():
        raise DemoError(f"recording {path} does not exist")
    try:
        with path.open(newline="") as f:
            reader = csv.DictReader(f)
            header = [h.strip() for h in (reader.fieldnames or [])]
            missing = [c for c in CSV_COLUMNS if c not in header]
            if missing:
                raise DemoError(f"{path}: missing column(s) {', '.join(missing)}; the header must contain "
                                f"{', '.join(CSV_COLUMNS)}")
            reader.fieldnames = header
            rows = list(reader)
    except UnicodeDecodeError as err:
        raise DemoError(f"{path} is not a text CSV file ({err})") from err
    except csv.Error as err:
        raise DemoError(f"{path} is not a valid CSV file ({err})") from err
    if len(rows) < MIN_SAMPLES:
        raise DemoError(f"{path}: a recording needs at least {MIN_SAMPLES} samples, found {len(rows)} row(s)")
    numeric = ["time", *JOINT_NAMES, *SCENARIO_COLUMNS]
    values = np.empty((len(rows), len(numeric)))
    for r, row in enumerate(rows, start=2):
        for c, name in enumerate(numeric):
            text = (row.get(name) or "").strip()
            try:
                values[r - 2, c] = float(text)
            except ValueError:
                raise DemoError(f"{path}, line {r}: column {name} must be a number, got {text!r}") from None
            if not np.isfinite(values[r - 2, c]):
                raise DemoError(f"{path}, line {r}: column {name} is not finite ({text!r})")
    times, joints, objects = values[:, 0], values[:, 1:7], values[:, 7:13]
    bad = np.flatnonzero(np.diff(times) <= 0)
    if len(bad):
        raise DemoError(f"{path}, line {bad[0] + 3}: time must increase strictly "
                        f"({times[bad[0]]} is followed by {times[bad[0] + 1]})")
    if np.ptp(objects, axis=0).max() > 1e-6:
        column = SCENARIO_COLUMNS[int(np.argmax(np.ptp(objects, axis=0)))]
        raise DemoError(f"{path}: column {column} changes between rows; goal and distraction must be the same "
                        "in every row of one recording")
    views = {(row.get("viewpoint") or "").strip() for row in rows}
    if len(views) != 1:
        raise DemoError(f"{path}: the viewpoint column must be the same in every row, found {sorted(views)}")
    try:
        viewpoint = Viewpoint.parse(views.pop())
    except ValueError as err:
        raise DemoError(f"{path}: {err}") from None
    if degrees:
        joints = np.radians(joints)
    limits = joint_limits(load_model())
    outside = (joints < limits[:, 0] - 1e-6) | (joints > limits[:, 1] + 1e-6)
    if outside.any():
        r, j = np.argwhere(outside)[0]
        hint = " (are they in degrees? pass --degrees)" if not degrees and np.abs(joints).max() > 2 * np.pi else ""
        raise DemoError(f"{path}, line {r + 2}: {JOINT_NAMES[j]} = {joints[r, j]:.4f} rad lies outside the xArm6's "
                        f"range [{limits[j, 0]:.4f}, {limits[j, 1]:.4f}]{hint}")
    scenario = Scenario(tuple(objects[0, :3]), tuple(objects[0, 3:]), viewpoint)
    return Demonstration(times - times[0], joints, scenario, source=f"imported:{path.name}", name=path.stem)


def write_recording_csv(demo: Demonstration, path: str | Path) -> Path:
    """Write a demonstration in the CSV import format (for round trips and as a template)."""
    path = Path(path)
    g, d, view = demo.scenario.goal, demo.scenario.distraction, demo.scenario.viewpoint.label

    def write(f) -> None:
        import io

        text = io.StringIO()
        writer = csv.writer(text)
        writer.writerow(CSV_COLUMNS)
        for t, q in zip(demo.times, demo.joints, strict=False):
            writer.writerow([repr(float(t)), *(repr(float(v)) for v in q), *g, *d, view])
        f.write(text.getvalue().encode())

    atomic_write(path, write)
    return path


def import_recordings(paths: Sequence[str | Path], out_dir: str | Path = DEFAULT_DEMOS_DIR,
                      degrees: bool = False) -> list[Path]:
    """Validate every CSV first (nothing is written if one is bad), then add them to the library."""
    out_dir = Path(out_dir)
    demos = [read_recording_csv(p, degrees) for p in paths]
    out_dir.mkdir(parents=True, exist_ok=True)
    new = []
    for path, demo in zip(paths, demos, strict=False):
        file = f"imported_{file_slug(Path(path).stem)}.npz"
        demo.save(out_dir / file)
        new.append((file, demo))
    add_to_index(out_dir, new)
    return [out_dir / f for f, _ in new]


# ---------------------------------------------------------------------- helpers
def file_slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in text)[:64] or "recording"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


