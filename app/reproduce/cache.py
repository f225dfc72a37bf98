"""Each stage's output, cached in the report folder (``<out>/stages/<name>.json``), so that a
rerun skips the stages it already finished. A stage's *stamp* names everything its output
depends on (its options and the fingerprints of the code and artefacts it reads); a cached
output with another stamp is computed again."""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from robot.files import atomic_write

FORMAT = "legible-reproduce-stage/1"


@dataclass
class StageRun:
    name: str
    value: Any
    seconds: float  # how long computing it took (in the run that computed it)
    cached: bool  # taken from the cache by this run


def stamp_of(parts: Any) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()


class StageCache:
    def __init__(self, out_dir: Path):
        self.folder = Path(out_dir) / "stages"
        self.runs: list[StageRun] = []

    def path(self, name: str) -> Path:
        return self.folder / f"{name}.json"

    def cached(self, name: str, stamp: str) -> dict | None:
        path = self.path(name)
        if not path.exists():
            return None
        try:
            data = json.loads(path.read_text())
        except ValueError:
            return None
        return data if data.get("format") == FORMAT and data.get("stamp") == stamp else None

    def forget(self, *names: str) -> None:
        for name in names:
            self.path(name).unlink(missing_ok=True)

    def run(self, name: str, parts: Any, compute: Callable[[], Any]) -> StageRun:
        """The stage's output: from the cache when its stamp matches, else computed and stored."""
        stamp = stamp_of(parts)
        hit = self.cached(name, stamp)
        if hit is not None:
            result = StageRun(name, hit["value"], hit["seconds"], True)
        else:
            started = time.monotonic()
            value = compute()
            result = StageRun(name, value, time.monotonic() - started, False)
            text = json.dumps({"format": FORMAT, "stamp": stamp, "seconds": result.seconds, "value": value},
                              default=_jsonable, allow_nan=True)
            atomic_write(self.path(name), lambda f: f.write(text.encode()))
        self.runs.append(result)
        return result


def _jsonable(value: Any) -> Any:
    import numpy as np

    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot cache a {type(value).__name__}")
