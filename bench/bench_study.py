"""Benchmark of the study server (`legible serve`, a real uvicorn on loopback), measured with a
lean client so that the numbers are the server's: several client processes, each speaking raw
HTTP/1.1 over keep-alive sockets from one asyncio loop (no HTTP library). Client CPU is reported
beside server CPU (on PostgreSQL also the CPU of the database processes that serve the server's
connections, found by their application_name), every figure beside a bare FastAPI endpoint
measured in the same run, and each line with the load average when it was measured. Requests
slower than the p99 target are counted per wall-clock second: bunched into a few seconds, they
are stalls of the machine, not a queue the server cannot drain.

Two loads, on SQLite and PostgreSQL:

SQLite runs twice: with its default ``synchronous=FULL`` (an fsync per commit, one writer at a
time) and with ``LEGIBLE_SQLITE_SYNCHRONOUS=NORMAL`` (durable across a server crash, not a power cut).

* paced: 500 participants at a human pace, one answer every 5 s each (100 answers/s). An answer
  cycle is what the page sends: GET trial, POST play, POST pause (1 s later), POST answer.
  Target: p99 of every request <= 50 ms.
* saturation: 64 participants answering as fast as the server lets them, with
  ``legible serve --workers 2`` on PostgreSQL (SQLite: one worker; it refuses more).
  Target: >= 300 answers/s on PostgreSQL.

    .venv/bin/python bench/bench_study.py [--backend sqlite|postgresql|both] [--participants 500]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from study_helpers import (  # noqa: E402
    POSTGRES_URL,
    catalogue_without_videos,
    drop_schema,
    fast_study,
    free_port,
    new_schema,
    postgres_unavailable,
)

from study.db import make_engine  # noqa: E402

P99_TARGET_MS = 50.0
SLOW_S = P99_TARGET_MS / 1000  # requests slower than the target are counted per wall-clock second
ANSWER_CYCLE = ("trial", "play", "pause", "answer")
SATURATION_TARGET = 300.0
CLIENT_PROCESSES = 4
BARE_APP = """
import sys, uvicorn
from fastapi import FastAPI
from pydantic import BaseModel
app = FastAPI()
class Body(BaseModel):
    t_pause: float | None = None
@app.get("/bare")
def bare_get():
    return {"ok": True}
@app.post("/bare")
def bare_post(body: Body):
    return {"ok": True}
uvicorn.run(app, host="127.0.0.1", port=int(sys.argv[1]), log_level="warning", timeout_keep_alive=30)
"""


# ---------------------------------------------------------------------- a raw HTTP/1.1 client
class Connection:
    """One keep-alive connection; ``request`` returns (status, body bytes)."""

    def __init__(self, port: int):
        self.port, self.reader, self.writer = port, None, None

    async def request(self, method: str, path: str, body: dict | None = None) -> tuple[int, bytes]:
        for attempt in range(3):
            try:
                if self.writer is None:
                    self.reader, self.writer = await asyncio.open_connection("127.0.0.1", self.port)
                payload = json.dumps(body).encode() if body is not None else b""
                head = (f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: {len(payload)}\r\n"
                        + ("Content-Type: application/json\r\n" if body is not None else "") + "\r\n")
                self.writer.write(head.encode() + payload)
                status_line = await self.reader.readuntil(b"\r\n")
                length = 0
                while (line := await self.reader.readuntil(b"\r\n")) != b"\r\n":
                    if line[:15].lower() == b"content-length:":
                        length = int(line[15:])
                return int(status_line.split()[1]), await self.reader.readexactly(length)
            except (ConnectionError, asyncio.IncompleteReadError):  # a dropped keep-alive: reconnect
                self.writer = None
                if attempt == 2:
                    raise
        raise AssertionError("unreachable")


async def one_participant(port: int, index: int, interval: float, stop_at: float, record: dict) -> None:
    """One client's participants, one after another until ``stop_at``: session, consent, then
    answer cycles (GET trial, play, pause, answer), one every ``interval`` seconds (0: as fast
    as possible); latencies go into ``record``."""
    conn = Connection(port)
    if interval:
        await asyncio.sleep((index * 0.01) % interval)  # arrivals spread over one interval
    round_ = 0
    while time.monotonic() < stop_at:
        await _session(conn, f"b{index}-{round_}", index, interval, stop_at, record)
        round_ += 1


async def _session(conn: Connection, name: str, index: int, interval: float, stop_at: float, record: dict) -> None:

    async def timed(kind: str, method: str, path: str, body: dict | None = None) -> tuple[int, bytes]:
        t0 = time.perf_counter()
        status, data = await conn.request(method, path, body)
        elapsed = time.perf_counter() - t0
        record.setdefault(kind, []).append(elapsed)
        if kind in ANSWER_CYCLE and elapsed > SLOW_S:
            record.setdefault("slow_at", []).append(int(time.time()))
        if status >= 400 and not (kind == "trial" and status == 409):
            record.setdefault("errors", []).append(f"{kind} {status} {data[:120]!r}")
        return status, data

    status, data = await timed("session", "POST", "/api/studies/paper/sessions", {"PROLIFIC_PID": name,
                                                                                    "SESSION_ID": "s"})
    if status != 200:
        await asyncio.sleep(0.1)
        return
    base = f"/api/sessions/{json.loads(data)['participant_id']}"
    await timed("consent", "POST", f"{base}/consent")
    while time.monotonic() < stop_at:
        cycle_start = time.monotonic()
        status, data = await timed("trial", "GET", f"{base}/trial")
        if status != 200:  # every trial answered: finish the session
            await timed("complete", "POST", f"{base}/questionnaire", {"answers": {}})
            await timed("complete", "POST", f"{base}/complete")
            return
        trial = json.loads(data)
        url = f"{base}/trials/{trial['trial_id']}"
        await timed("play", "POST", f"{url}/play")
        t_pause = 1.0 if interval else 0.0
        if interval:
            await asyncio.sleep(1.05)  # watching
        await timed("pause", "POST", f"{url}/pause", {"t_pause": t_pause})
        status, _ = await timed("answer", "POST", f"{url}/answer", {"paused": True, "guess": trial["choices"][index % 2]})
        if status == 200:
            record["answers"] = record.get("answers", 0) + 1
        if interval:
            await asyncio.sleep(max(0.0, interval - (time.monotonic() - cycle_start)))


async def bare_participant(port: int, index: int, interval: float, stop_at: float, record: dict) -> None:
    """The same request pattern against the bare endpoint."""
    conn = Connection(port)
    if interval:
        await asyncio.sleep((index * 0.01) % interval)
    while time.monotonic() < stop_at:
        cycle_start = time.monotonic()
        for kind, method, body in (("trial", "GET", None), ("play", "POST", {}), ("pause", "POST", {"t_pause": 1.0}),
                                   ("answer", "POST", {"t_pause": 1.0})):
            t0 = time.perf_counter()
            await conn.request(method, "/bare", body)
            record.setdefault(kind, []).append(time.perf_counter() - t0)
            if kind == "play" and interval:
                await asyncio.sleep(1.05)
        record["answers"] = record.get("answers", 0) + 1
        if interval:
            await asyncio.sleep(max(0.0, interval - (time.monotonic() - cycle_start)))


def client_process(args: tuple) -> dict:
    port, indices, interval, seconds, bare = args
    record: dict = {}
    stop_at = time.monotonic() + seconds
    drive = bare_participant if bare else one_participant

    async def main() -> None:
        await asyncio.gather(*(drive(port, i, interval, stop_at, record) for i in indices))

    cpu0, t0 = time.process_time(), time.perf_counter()
    asyncio.run(main())
    record["cpu"], record["wall"] = time.process_time() - cpu0, time.perf_counter() - t0
    return record


# ---------------------------------------------------------------------- servers and CPU
def tree_cpu(pid: int) -> float:
    """CPU seconds (user + system) of a process and all its descendants, from /proc."""
    tick = os.sysconf("SC_CLK_TCK")
    total, children = 0.0, {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            children.setdefault(int(fields[1]), []).append((int(entry.name), fields))
    stack = [pid]
    try:
        own = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()
        total += (int(own[11]) + int(own[12])) / tick
    except OSError:
        return 0.0
    while stack:
        for child, fields in children.get(stack.pop(), []):
            total += (int(fields[11]) + int(fields[12])) / tick
            stack.append(child)
    return total


def wait_listening(proc, port: int, log: Path) -> None:
    import socket

    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited: {log.read_text()[-1500:]}")
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                time.sleep(1.0 if "worker" in log.read_text() else 0.2)  # workers start after the bind
                return
        except OSError:
            time.sleep(0.1)
    raise RuntimeError("server did not start")


def start_study_server(data_dir: Path, port: int, url: str, schema: str, workers: int, extra_env: dict):
    env = {**os.environ, "DATABASE_URL": url, "LEGIBLE_SESSION_RATE_LIMIT": "", "LEGIBLE_STUDY_TOKEN": "bench",
           **extra_env}
    if schema:
        env["LEGIBLE_DATABASE_SCHEMA"] = schema
    log = data_dir / f"serve-{port}.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--no-build", "--port", str(port),
                                 "--data-dir", str(data_dir), "--workers", str(workers)],
                                stdout=out, stderr=subprocess.STDOUT, cwd=ROOT, env=env)
    wait_listening(proc, port, log)
    return proc


def process_cpu(pid: int) -> float:
    try:
        fields = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def backend_pids(application_name: str) -> list[int]:
    """PostgreSQL's server processes for the study server's connections (named by application_name)."""
    import sqlalchemy

    engine = sqlalchemy.create_engine(POSTGRES_URL)
    with engine.connect() as conn:
        pids = conn.execute(sqlalchemy.text("SELECT pid FROM pg_stat_activity WHERE application_name = :name"),
                            {"name": application_name}).scalars().all()
    engine.dispose()
    return list(pids)


def load(port: int, participants: int, interval: float, seconds: float, bare: bool, server_pid: int,
         application_name: str = "") -> dict:
    shares = [list(range(k, participants, CLIENT_PROCESSES)) for k in range(CLIENT_PROCESSES)]
    backends0 = {pid: process_cpu(pid) for pid in backend_pids(application_name)} if application_name else {}
    cpu0, t0 = tree_cpu(server_pid), time.perf_counter()
    with multiprocessing.get_context("spawn").Pool(CLIENT_PROCESSES) as pool:
        records = pool.map(client_process, [(port, s, interval, seconds, bare) for s in shares if s])
    wall = time.perf_counter() - t0
    # A backend opened during the run started at 0 s; one closed during it is not counted (the
    # pools keep their connections, so these are few).
    database_cpu = sum(process_cpu(pid) - backends0.get(pid, 0.0) for pid in backend_pids(application_name)) \
        if application_name else 0.0
    out = {"wall": wall, "server_cpu": tree_cpu(server_pid) - cpu0, "client_cpu": sum(r["cpu"] for r in records),
           "database_cpu": database_cpu,
           "answers": sum(r.get("answers", 0) for r in records), "errors": sum((r.get("errors", []) for r in records), []),
           "slow_at": sum((r.get("slow_at", []) for r in records), [])}
    for kind in ("trial", "play", "pause", "answer"):
        out[kind] = np.asarray(sum((r.get(kind, []) for r in records), [])) * 1000
    out["all"] = np.concatenate([out[k] for k in ("trial", "play", "pause", "answer")])
    return out


def report(name: str, r: dict, target: str = "") -> None:
    p = lambda a, q: float(np.percentile(a, q)) if len(a) else float("nan")  # noqa: E731
    per_answer = r["server_cpu"] / max(r["answers"], 1) * 1000
    database = (f" + PostgreSQL {r['database_cpu'] / max(r['answers'], 1) * 1000:4.1f} ms"
                if r.get("database_cpu") else "")
    print(f"{name:44s} answers={r['answers']:5d} answers/s={r['answers'] / r['wall']:6.1f} "
          f"p50={p(r['all'], 50):6.1f}ms p99={p(r['all'], 99):7.1f}ms (answer p99 {p(r['answer'], 99):6.1f}ms) "
          f"server CPU={r['server_cpu']:5.1f}s ({per_answer:4.1f} ms/answer cycle{database}) "
          f"client CPU={r['client_cpu']:5.1f}s errors={len(r['errors'])} load={os.getloadavg()[0]:.1f} {target}",
          flush=True)
    if r["errors"]:
        print("   first errors:", r["errors"][:3], flush=True)
    if r.get("slow_at"):
        # Slow requests that bunch into a few seconds are stalls (the machine, the disk), not a steady queue.
        per_second = np.bincount(np.asarray(r["slow_at"]) - min(r["slow_at"]))
        worst = np.sort(per_second)[::-1][:3]
        print(f"   requests over {P99_TARGET_MS:.0f} ms: {len(r['slow_at'])} of {len(r['all'])}, in "
              f"{int((per_second > 0).sum())} of {r['wall']:.0f} s; the worst 3 s hold {int(worst.sum())}", flush=True)


# ---------------------------------------------------------------------- runs
def bare_runs(participants: int, interval: float, paced_seconds: float, saturation_seconds: float) -> None:
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-c", BARE_APP, str(port)], cwd=ROOT)
    try:
        wait_listening(proc, port, Path(os.devnull))
        report("bare FastAPI, paced", load(port, participants, interval, paced_seconds, True, proc.pid))
        report("bare FastAPI, saturation (1 proc)", load(port, 64, 0.0, saturation_seconds, True, proc.pid))
    finally:
        proc.kill()
        proc.wait(10)


# (label, database, extra environment of the server)
VARIANTS = {"sqlite": ("sqlite", {}),
            "sqlite synchronous=NORMAL": ("sqlite", {"LEGIBLE_SQLITE_SYNCHRONOUS": "NORMAL"}),
            "postgresql": ("postgresql", {})}


def study_runs(label: str, participants: int, interval: float, paced_seconds: float, saturation_seconds: float,
               workers: int) -> None:
    backend, extra_env = VARIANTS[label]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for mode in ("paced", "saturation"):
            url, schema = (f"sqlite:///{tmp / mode / 'study.db'}", "") if backend == "sqlite" else (POSTGRES_URL, new_schema())
            # The server's connections carry a name, so that their PostgreSQL processes' CPU is counted too.
            application_name = f"bench-{schema}" if schema else ""
            (tmp / mode).mkdir()
            n_workers = workers if mode == "saturation" and backend == "postgresql" else 1
            try:
                engine = make_engine(url, schema or None)
                # The default study's design (serve brings the stored study up to date with it): 10 trials each.
                catalogue_without_videos(engine, fast_study(), tmp / mode / "clips", duration=4.0)
                engine.dispose()
                port = free_port()
                served_url = f"{url}?application_name={application_name}" if application_name else url
                proc = start_study_server(tmp / mode, port, served_url, schema, n_workers, extra_env)
                try:
                    if mode == "paced":
                        r = load(port, participants, interval, paced_seconds, False, proc.pid, application_name)
                        ok = np.percentile(r["all"], 99) <= P99_TARGET_MS
                        report(f"{label}, paced, 1 worker", r,
                               f"target p99 <= {P99_TARGET_MS:.0f} ms: {'met' if ok else 'NOT met'}")
                    else:
                        r = load(port, 64, 0.0, saturation_seconds, False, proc.pid, application_name)
                        rate = r["answers"] / r["wall"]
                        verdict = "met" if rate >= SATURATION_TARGET else "NOT met"
                        target = (f"target >= {SATURATION_TARGET:.0f} answers/s: {verdict}"
                                  if backend == "postgresql" else "")
                        report(f"{label}, saturation, {n_workers} worker(s)", r, target)
                finally:
                    proc.terminate()
                    proc.wait(20)
            finally:
                if schema:
                    drop_schema(schema)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", choices=["sqlite", "postgresql", "both"], default="both")
    parser.add_argument("--participants", type=int, default=500)
    parser.add_argument("--interval", type=float, default=5.0, help="seconds between one participant's answers")
    parser.add_argument("--paced-seconds", type=float, default=40.0)
    parser.add_argument("--saturation-seconds", type=float, default=20.0)
    parser.add_argument("--workers", type=int, default=2, help="uvicorn workers for PostgreSQL's saturation run")
    args = parser.parse_args()
    load1 = os.getloadavg()[0]
    print(f"study bench: {os.cpu_count()} CPUs, load average {load1:.1f} at start (other work on the machine "
          f"slows every figure alike); {CLIENT_PROCESSES} raw-HTTP client processes; an answer cycle = GET trial, "
          "POST play, POST pause, POST answer", flush=True)
    bare_runs(args.participants, args.interval, args.paced_seconds, args.saturation_seconds)
    for label, (backend, _) in VARIANTS.items():
        if args.backend not in ("both", backend):
            continue
        if backend == "postgresql" and (reason := postgres_unavailable()):
            print(f"postgresql skipped: {reason}")
            continue
        study_runs(label, args.participants, args.interval, args.paced_seconds, args.saturation_seconds, args.workers)
    print(f"load average {os.getloadavg()[0]:.1f} at the end", flush=True)


if __name__ == "__main__":
    main()
