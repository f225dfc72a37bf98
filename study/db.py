"""Database engines: SQLite under ``data/`` by default (WAL mode, the file readable by its owner
only), any SQLAlchemy URL given (the service's settings read ``DATABASE_URL``; PostgreSQL is
tested). Optional ``schema`` keeps several deployments (or test runs) apart inside one
PostgreSQL database. Columns added since a database was created are added on start."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sqlalchemy import Connection, DefaultClause, event, inspect, text
from sqlalchemy.engine import Engine, make_url
from sqlalchemy.engine.interfaces import DBAPIConnection
from sqlalchemy.exc import DisconnectionError
from sqlalchemy.pool import ConnectionPoolEntry, PoolProxiedConnection
from sqlmodel import SQLModel, create_engine

from robot.paths import runtime_dir
from study import models  # noqa: F401  (registers the tables)

DEFAULT_DATA_DIR = runtime_dir()
SQLITE_BUSY_TIMEOUT_S = 30.0


def default_database_url(data_dir: str | Path = DEFAULT_DATA_DIR) -> str:
    return f"sqlite:///{Path(data_dir) / 'study.db'}"


def is_sqlite(url: str) -> bool:
    return make_url(url).get_backend_name() == "sqlite"


def _private_file(path: Path) -> None:
    """Create ``path`` empty and owner-only if absent, else make it owner-only: it holds the
    truth about every clip and the participants' Prolific ids. SQLite gives its -wal and -shm
    files the database file's mode."""
    path.parent.mkdir(parents=True, exist_ok=True)
    os.close(os.open(path, os.O_WRONLY | os.O_CREAT, 0o600))
    for part in (path, path.with_name(path.name + "-wal"), path.with_name(path.name + "-shm")):
        if part.exists():
            os.chmod(part, 0o600)


def _add_missing_columns(engine: Engine) -> None:
    """``create_all`` makes missing tables, never missing columns: add the columns this version
    introduced to a database an older version created (each has a default), and start the
    study's sequence counter after the numbers already taken."""
    inspector = inspect(engine)
    with engine.begin() as conn:
        for table in SQLModel.metadata.sorted_tables:
            if not inspector.has_table(table.name):
                continue
            present = {c["name"] for c in inspector.get_columns(table.name)}
            for column in table.columns:
                if column.name in present:
                    continue
                kind = column.type.compile(dialect=engine.dialect)
                # Our server defaults are all literal DefaultClauses ("0", ""), never computed ones.
                default = column.server_default.arg if isinstance(column.server_default, DefaultClause) else None
                clause = f" DEFAULT '{default}'" if default is not None else ""
                conn.execute(text(f'ALTER TABLE {table.name} ADD COLUMN "{column.name}" {kind}{clause}'))
                if (table.name, column.name) == ("study", "next_sequence"):
                    conn.execute(text("UPDATE study SET next_sequence = (SELECT COALESCE(MAX(p.sequence) + 1, 0) "
                                      "FROM participant p WHERE p.study_id = study.id)"))


def describe_url(url: str) -> str:
    """The URL without its password, for printing."""
    return make_url(url).render_as_string(hide_password=True)


SQLITE_SYNCHRONOUS = ("FULL", "NORMAL")
# Each process's pool: up to the thread pool's 40 connections in use, 10 kept when idle (two
# engines per server process, so two workers stay well under PostgreSQL's 100 connections).
POOL_SIZE, POOL_OVERFLOW = 10, 30
# A pooled PostgreSQL connection idle longer than this is pinged before use (a server restart
# closes it); a busy one is not, as a ping per checkout is a round trip per request.
PING_AFTER_IDLE_S = 10.0


def make_engine(url: str | None = None, schema: str | None = None, data_dir: str | Path = DEFAULT_DATA_DIR,
                create: bool = True, sqlite_synchronous: str = "FULL", autocommit: bool = False) -> Engine:
    """``sqlite_synchronous``: FULL (default) puts every acknowledged commit on disk before the
    answer, even across a power cut, at one fsync per commit (about 6 ms on this machine's disk,
    and SQLite has one writer at a time); NORMAL (WAL mode) keeps every acknowledged commit
    across a crash or SIGKILL of the server but may lose the last ones to a power cut or an
    operating-system crash, and commits without waiting for the disk.

    ``autocommit``: every connection of the engine in AUTOCOMMIT from its first use (each
    statement its own transaction: no BEGIN or COMMIT round trips), for code whose writes are
    single atomic statements (study.trials). Set per engine, not per checkout: switching a
    pooled psycopg2 connection back and forth costs a round trip each way."""
    sqlite_synchronous = sqlite_synchronous.upper()
    if sqlite_synchronous not in SQLITE_SYNCHRONOUS:
        raise ValueError(f"sqlite_synchronous must be one of {', '.join(SQLITE_SYNCHRONOUS)}")
    url = url or default_database_url(data_dir)
    parsed = make_url(url)
    isolation = {"isolation_level": "AUTOCOMMIT"} if autocommit else {}
    if parsed.get_backend_name() == "sqlite":
        if parsed.database and parsed.database != ":memory:":
            _private_file(Path(parsed.database))
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": SQLITE_BUSY_TIMEOUT_S},
                               pool_size=POOL_SIZE, max_overflow=POOL_OVERFLOW, **isolation)

        @event.listens_for(engine, "connect")
        def _pragmas(dbapi_conn: DBAPIConnection, _record: ConnectionPoolEntry) -> None:
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute(f"PRAGMA synchronous={sqlite_synchronous}")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute(f"PRAGMA busy_timeout={int(SQLITE_BUSY_TIMEOUT_S * 1000)}")
            cur.close()
    else:
        connect_args = {"options": f"-csearch_path={schema}"} if schema else {}
        engine = create_engine(url, connect_args=connect_args, pool_size=POOL_SIZE, max_overflow=POOL_OVERFLOW,
                               **isolation)
        _ping_when_idle(engine)
        if schema and create:
            with engine.begin() as conn:
                conn.execute(text(f'CREATE SCHEMA IF NOT EXISTS "{schema}"'))
    if create:
        SQLModel.metadata.create_all(engine)
        _add_missing_columns(engine)
    return engine


def _ping_when_idle(engine: Engine) -> None:
    """Pessimistic disconnect handling for connections that sat idle (SQLAlchemy's pattern of
    raising DisconnectionError at checkout: the pool drops the connection and opens another).
    ``pool_pre_ping`` would ping at every checkout, one extra round trip per request."""

    @event.listens_for(engine, "checkin")
    def _idle_from(_dbapi_conn: DBAPIConnection, record: ConnectionPoolEntry) -> None:
        record.info["idle_since"] = time.monotonic()

    @event.listens_for(engine, "checkout")
    def _alive(dbapi_conn: DBAPIConnection, record: ConnectionPoolEntry, _proxy: PoolProxiedConnection) -> None:
        since = record.info.get("idle_since")
        if since is None or time.monotonic() - since < PING_AFTER_IDLE_S:
            return
        try:
            cur = dbapi_conn.cursor()
            cur.execute("SELECT 1")
            cur.close()
        except Exception as err:  # any failure of the ping means this connection is gone
            raise DisconnectionError(f"pooled connection is gone: {err}") from err


_SQLITE_WRITERS: dict[str, threading.Lock] = {}
_SQLITE_WRITERS_GUARD = threading.Lock()


@contextmanager
def one_writer(conn: Connection) -> Iterator[None]:
    """Around a write transaction (its first write to its commit). SQLite lets one writer in at
    a time, and a writer that finds the database locked sleeps in growing steps (1, 2, 5, ...
    up to 100 ms) before it tries again: under load, those sleeps were most of an answer's
    latency. So the writers of one process queue here instead, in order, and meet SQLite one
    at a time (another process, such as the CLI, still meets its busy timeout). Both of a
    server's engines on one database file share the queue. PostgreSQL: nothing to do."""
    if conn.dialect.name != "sqlite":
        yield
        return
    with _SQLITE_WRITERS_GUARD:
        lock = _SQLITE_WRITERS.setdefault(conn.engine.url.database or "", threading.Lock())
    with lock:
        yield
