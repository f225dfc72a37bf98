"""Helpers for tests and benchmarks: a small, fast version of the shipped study that every
machine can build (every planner name is played by the straight-line planner, clips are tiny
and short), so nothing depends on trained artefacts."""

from __future__ import annotations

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
POSTGRES_URL = "postgresql+psycopg2://postgres@127.0.0.1:5432/test"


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
        return f"PostgreSQL not reachable at {url}: {type(err).__name__}: {str(err).splitlines()[0]}"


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
                    database_schema=sys.argv[3] or None, token=sys.argv[4])
uvicorn.run(create_app(settings), host="127.0.0.1", port=int(sys.argv[5]), log_level="warning",
            timeout_keep_alive=30)
"""


def start_server(data_dir, port: int, token: str, database_url: str = "", schema: str = "", python: str | None = None):
    """A real uvicorn serving the study app in a child process; returns the Popen once it answers."""
    import subprocess
    import sys
    import time

    import httpx

    from pathlib import Path

    log_path = Path(data_dir) / f"server-{port}.log"
    log = open(log_path, "ab")  # a file, not a pipe: a chatty server must never block on its output
    proc = subprocess.Popen([python or sys.executable, "-c", SERVER_SCRIPT, str(data_dir), database_url, schema, token,
                             str(port)], stdout=log, stderr=subprocess.STDOUT)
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
    """Record the study's clips without rendering (for servers whose video is never played)."""
    from sqlmodel import Session

    from study.catalogue import clip_specs, ensure_study, register_clip

    from pathlib import Path

    with Session(engine) as session:
        study = ensure_study(session, definition)
        for i, spec in enumerate(clip_specs(definition)):
            colors = ("blue", "orange") if i % 2 else ("orange", "blue")
            register_clip(session, study, Path(clips_dir), spec.role, spec.planner, spec.viewpoint,
                          spec.scenario_json, duration, *colors, repetition=spec.repetition,
                          scenario_index=spec.scenario_index, scenario_name=spec.scenario_name)
