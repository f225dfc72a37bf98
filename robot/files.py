"""Writing files: so that a reader never sees half of one, and JSON from what the code holds."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np


def atomic_write(path: str | Path, write: Callable[[BinaryIO], object]) -> None:
    """Write through a temporary file in the same folder, then rename over ``path``.

    The file is world-readable like any other output (mkstemp would leave it 0600); on any
    error the temporary file is removed and ``path`` keeps its old content."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def jsonable(value: Any) -> Any:
    """``value`` as ``json.dumps`` takes it: tuples (frozen configs) as lists, NumPy scalars and
    arrays (planner and rollout metadata) as Python numbers and lists, through dicts and lists."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def tuples_from_json(value: Any) -> Any:
    """JSON lists back to the tuples the frozen configs hold (``jsonable``'s inverse for them),
    through nested lists."""
    return tuple(tuples_from_json(v) for v in value) if isinstance(value, list) else value
