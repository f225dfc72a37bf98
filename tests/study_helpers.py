"""Helpers for the study's tests and benchmarks (not part of the installed packages): a small,
fast version of the shipped study that every machine can build (every planner name is played by
the straight-line planner, clips are tiny and short), so nothing depends on trained artefacts;
PostgreSQL schemas of their own; a real uvicorn in a child process."""

from __future__ import annotations

import os
from dataclasses import replace

from study.definition import RenderSpec, StudyDefinition, load_study

FAST_RENDER = RenderSpec(width=160, height=128, fps=5, format="mp4")


def fast_study(slug: str = "paper", duration: float = 1.0, fmt: str = "mp4", **changes) -> StudyDefinition:
    return replace(load_study(), slug=slug, render=replace(FAST_RENDER, format=fmt), **changes)


def straight_planners(duration: float = 1.0) -> dict:
    """Every planner name mapped to one straight-line planner of ``duration`` seconds."""
    from planners.straight import StraightPlanner

    planner = StraightPlanner(duration=duration)
    return {name: planner for name in ("expert", "bc", "sac", "rlmix", "straight")}


# ---------------------------------------------------------------------- databases, servers
POSTGRES_URL_ENV = "LEGIBLE_TEST_POSTGRES_URL"
POSTGRES_URL = os.environ.get(POSTGRES_URL_ENV) or "postgresql+psycopg2://postgres@127.0.0.1:5432/test"


def postgres_unavailable(url: str = POSTGRES_URL) -> str | None:
    """None when PostgreSQL answers at ``url``, else why not (for pytest.skip)."""
    import sqlalchemy

    try:
        engine = sqlalchemy.create_engine(url, connect_args={"connect_timeout": 3})
        with engine.connect() as conn:
            conn.execute(sqlalchemy.text("SELECT 1"))
        engine.dispose()
        return None
    except Exception as err:  # noqa: BLE001
        return (f"PostgreSQL not reachable at {url} (set {POSTGRES_URL_ENV} to another server): "
                f"{type(err).__name__}: {str(err).splitlines()[0]}")


def new_schema() -> str:
    import secrets

    return f"legible_test_{secrets.token_hex(6)}"


def drop_schema(schema: str, url: str = POSTGRES_URL) -> None:
    import sqlalchemy

    engine = sqlalchemy.create_engine(url)
    with engine.begin() as conn:
        conn.execute(sqlalchemy.text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
    engine.dispose()


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


SERVER_SCRIPT = """
import os, sys, uvicorn
from pathlib import Path
from app.api import Settings, create_app
settings = Settings(data_dir=Path(sys.argv[1]), database_url=sys.argv[2] or None,
                    database_schema=sys.argv[3] or None, token=sys.argv[4], session_rate_limit=sys.argv[6])
uvicorn.run(create_app(settings), host="127.0.0.1", port=int(sys.argv[5]), log_level="warning",
            timeout_keep_alive=30)
"""


def start_server(data_dir, port: int, token: str, database_url: str = "", schema: str = "", python: str | None = None,
                 session_rate_limit: str = ""):
    """A real uvicorn serving the study app in a child process; returns the Popen once it answers.
    The rate limit on new sessions is off unless given (tests start many from one address)."""
    import subprocess
    import sys
    import time
    from pathlib import Path

    import httpx

    log_path = Path(data_dir) / f"server-{port}.log"
    log = open(log_path, "ab")  # a file, not a pipe: a chatty server must never block on its output
    proc = subprocess.Popen([python or sys.executable, "-c", SERVER_SCRIPT, str(data_dir), database_url, schema, token,
                             str(port), session_rate_limit], stdout=log, stderr=subprocess.STDOUT)
    log.close()
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited: {log_path.read_text()[-2000:]}")
        try:
            httpx.get(f"http://127.0.0.1:{port}/api/openapi.json", timeout=1.0)
            return proc
        except httpx.HTTPError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("server did not start within 60 s")


def catalogue_without_videos(engine, definition, clips_dir, duration: float = 4.0) -> None:
    """Record the study's clips without rendering (for servers whose video is never played):
    each an empty file, goal colours alternating, every motion in both colour assignments (the
    second with the colours exchanged), as the catalogue records them."""
    from pathlib import Path

    from sqlmodel import Session

    from study.catalogue import ensure_study
    from study.clip_specs import clip_specs
    from study.models import Clip

    clips_dir = Path(clips_dir)
    clips_dir.mkdir(parents=True, exist_ok=True)
    with Session(engine) as session:
        study = ensure_study(session, definition)
        for i, spec in enumerate(clip_specs(definition)):
            colors = ("blue", "orange") if i % 2 else ("orange", "blue")
            for assignment in (0, 1):
                goal, distraction = colors if assignment == 0 else colors[::-1]
                clip = Clip(study_id=study.id, role=spec.role, planner=spec.planner, viewpoint=spec.viewpoint,
                            scenario_json=spec.scenario_json, goal_color=goal, distraction_color=distraction,
                            duration=duration, frames=int(duration * 25), fps=25, width=160, height=128,
                            filename="", repetition=spec.repetition, scenario_index=spec.scenario_index,
                            scenario_name=spec.scenario_name, color_assignment=assignment, motion_id=f"m{i}")
                clip.filename = f"{clip.id}.mp4"
                (clips_dir / clip.filename).write_bytes(b"")
                session.add(clip)
        session.commit()


def watched(engine, trial_id: str, seconds: float) -> None:
    """Move a trial's recorded playback start ``seconds`` into the past, as if the participant
    had watched that long (API tests answer at once, faster than any person could)."""
    from datetime import timedelta

    from sqlalchemy import update
    from sqlmodel import Session

    from study.models import Trial, utcnow

    with Session(engine) as session:
        session.execute(update(Trial).where(Trial.id == trial_id).values(
            play_started_at=utcnow() - timedelta(seconds=seconds)))
        session.commit()
