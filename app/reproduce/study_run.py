"""One study file through the real service: its clips built with their motions (into the report
folder's own data directory), ``legible serve`` on a free local port in a child process, the model
participants through its HTTP API (``app.simulate``), and what the server scored.

A clip that fails its checks is kept (the build's allow-weak path) and listed in the report: a
study whose scenes fall short of a check is reported as such, not left out. Every simulation
starts from a fresh copy of the built catalogue's database, so a rerun after an interruption
counts only its own model participants."""

from __future__ import annotations

import json
import os
import secrets
import socket
import sqlite3
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from app.reproduce.cache import StageCache
from app.reproduce.config import ReproduceConfig
from app.reproduce.stages import Artefacts
from study.definition import StudyDefinition, load_study
from study.shipped_clips import code_fingerprint, files_fingerprint

SERVER_START_TIMEOUT_S = 180.0  # `legible serve` imports the whole stack; slow on a loaded machine
# The code a simulation's result depends on beyond the clips (model, simulator, scoring, results).
SIMULATION_SOURCES = tuple(Path(__file__).resolve().parents[2] / name for name in (
    "app/simulate.py", "study/model_observer.py", "study/scoring.py", "study/results.py", "study/trials.py",
    "robot/legibility.py"))


def run_study(cache: StageCache, config: ReproduceConfig, study_file: Path, artefacts: Artefacts) -> dict:
    """Clips, then the simulation, of one study file: each a cached stage."""
    definition = load_study(study_file)
    work = Path(config.out_dir) / "studies" / definition.slug
    database = work / "data" / "catalogue.db"
    clip_parts = {"study": definition.to_dict(), "code": code_fingerprint(), "artefacts": artefacts.fingerprint,
                  "color_secret": color_secret(config),
                  "motions": files_fingerprint((Path(__file__).resolve().parents[2] / "study" / "clip_motions.py",))}
    if not database.exists():  # the built study was deleted: build and simulate again
        cache.forget(f"clips-{definition.slug}", f"simulation-{definition.slug}")
    clips = cache.run(f"clips-{definition.slug}", clip_parts,
                      lambda: build_clips(definition, work, artefacts, config.workers, color_secret(config))).value
    sim_parts = {"clips": clip_parts, "participants": config.participants, "seed": config.seed,
                 "observer": asdict(config.observer), "code": files_fingerprint(SIMULATION_SOURCES)}
    simulation = cache.run(f"simulation-{definition.slug}", sim_parts,
                           lambda: simulate_study(definition, Path(study_file), work, config)).value
    return {"slug": definition.slug, "title": definition.title, "timing": definition.timing,
            "study_file": str(study_file), "planners": list(definition.planners),
            "viewpoints": list(definition.viewpoints), "clips": clips, "simulation": simulation}


# ---------------------------------------------------------------------- clips
def color_secret(config: ReproduceConfig) -> str:
    """The colour secret of the run's studies, from its seed: which colour each clip's goal wears
    and which colour version each model participant sees are then the same in every run with
    that seed (a deployment keeps its secret private; a reproduction has nothing to hide)."""
    return f"legible-reproduce-seed-{config.seed}"


def build_clips(definition: StudyDefinition, work: Path, artefacts: Artefacts, workers: int | None,
                secret: str) -> dict:
    from app.api.settings import Settings
    from app.cli_study import build_with_progress
    from study.db import make_engine

    data_dir = work / "data"
    data_dir.mkdir(parents=True, exist_ok=True)
    os.chmod(data_dir, 0o700)
    settings = Settings(data_dir=data_dir, database_url=f"sqlite:///{data_dir / 'catalogue.db'}", color_secret=secret)
    engine = make_engine(settings.resolved_database_url(), data_dir=data_dir)
    try:
        report, motions = build_with_progress(engine, definition, settings.clips_dir,
                                              planners=artefacts.overrides or None, allow_weak=True, workers=workers,
                                              color_secret=settings.resolve_color_secret(),
                                              shipped_dir=artefacts.shipped_dir)
    finally:
        engine.dispose()
    # The checks of every motion built so far (a resumed build reuses clips without checking them again).
    checks_path = work / "checks.json"
    checks = json.loads(checks_path.read_text()) if checks_path.exists() else {}
    checks.update({check.label: {**asdict(check), "line": check.line()} for check in report.checks})
    checks_path.write_text(json.dumps(checks, indent=1))
    motion_count = (len(report.built) + len(report.reused)) // 2  # two colour renderings per motion
    return {"unchecked": max(0, motion_count - len(checks)),
            "rendered": len(report.built) - len(report.shipped), "shipped": len(report.shipped),
            "reused": len(report.reused), "missing_planners": report.missing,
            "weak": sorted(label for label, check in checks.items() if check["failures"]),
            "refused": report.refused, "checks": [checks[label] for label in sorted(checks)],
            "motions": asdict(motions)}


# ---------------------------------------------------------------------- serving and simulating
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fresh_database(source: Path, target: Path) -> None:
    """``target``: a consistent copy of the SQLite database ``source`` (SQLite's backup API)."""
    for leftover in (target, target.with_name(target.name + "-wal"), target.with_name(target.name + "-shm")):
        leftover.unlink(missing_ok=True)
    with sqlite3.connect(source) as src, sqlite3.connect(target) as dst:
        src.backup(dst)
    src.close()
    dst.close()


def start_server(study_file: Path, data_dir: Path, database: Path, port: int, token: str, log_path: Path,
                 slug: str, secret: str) -> subprocess.Popen:
    """``legible serve --no-build`` on 127.0.0.1:port in a child process; returns once it answers."""
    import httpx

    env = {k: v for k, v in os.environ.items() if k not in ("LEGIBLE_DATABASE_SCHEMA", "LEGIBLE_DATABASE_URL")}
    env.update({"LEGIBLE_STUDY_TOKEN": token, "DATABASE_URL": f"sqlite:///{database}", "LEGIBLE_COLOR_SECRET": secret,
                "LEGIBLE_SQLITE_SYNCHRONOUS": "NORMAL", "MUJOCO_GL": env.get("MUJOCO_GL", "egl")})
    command = [sys.executable, "-m", "app.cli", "serve", "--no-build", "--host", "127.0.0.1", "--port", str(port),
               "--study", str(study_file), "--data-dir", str(data_dir)]
    with open(log_path, "ab") as log:  # a file, not a pipe: the server must never block on its output
        server = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env)
    deadline = time.monotonic() + SERVER_START_TIMEOUT_S
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise RuntimeError(f"legible serve exited ({server.returncode}): {log_path.read_text()[-2000:]}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/studies/{slug}", timeout=2.0).status_code == 200:
                return server
        except httpx.HTTPError:
            pass
        time.sleep(0.25)
    stop_server(server)
    raise RuntimeError(f"legible serve did not answer within {SERVER_START_TIMEOUT_S:.0f} s (log: {log_path})")


def stop_server(server: subprocess.Popen) -> None:
    server.terminate()
    try:
        server.wait(15)
    except subprocess.TimeoutExpired:
        server.kill()
        server.wait(15)


def simulate_study(definition: StudyDefinition, study_file: Path, work: Path, config: ReproduceConfig) -> dict:
    import httpx

    from app.cli_simulate import simulate_with_progress

    data_dir = work / "data"
    database = data_dir / "simulation.db"
    fresh_database(data_dir / "catalogue.db", database)
    port, token = free_port(), secrets.token_urlsafe(24)
    url = f"http://127.0.0.1:{port}"
    server = start_server(study_file, data_dir, database, port, token, work / "server.log", definition.slug,
                          color_secret(config))
    try:
        report = simulate_with_progress(url, token, definition, config.participants, config.seed, config.observer)
        auth = {"Authorization": f"Bearer {token}"}
        base = f"{url}/api/researcher/studies/{definition.slug}"
        results = httpx.get(f"{base}/results", params={"participants": "simulated"}, headers=auth, timeout=300)
        exported = httpx.get(f"{base}/export.json", headers=auth, timeout=300)
        results.raise_for_status()
        exported.raise_for_status()
    finally:
        stop_server(server)
    scored = results.json()
    return {"url": url, "participants_requested": config.participants, "completed": report.completed,
            "failed": [{"index": p.index, "error": p.error} for p in report.failed[:10]],
            "failed_count": len(report.failed), "seconds": report.seconds, "warnings": report.warnings,
            "results": {key: scored[key] for key in ("conditions", "ci_method", "progress", "counting", "population")}
            | {"participants": [{"participant_id": p["participant_id"], "excluded": p["excluded"],
                                 "exclusion": p["exclusion"], "completed": p["completed"]}
                                for p in scored["participants"]]},
            "trials": [_trial(t) for t in exported.json()["trials"] if t["simulated"]]}


def _trial(row: dict[str, Any]) -> dict[str, Any]:
    keys = ("participant_id", "role", "planner", "viewpoint", "scenario_index", "score", "correct", "paused",
            "t_pause", "excluded_because", "answered_at")
    return {key: row[key] for key in keys}
