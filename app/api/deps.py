"""How endpoints reach the database: the participant requests run their work on the app's own
database threads (``on_session`` with an ORM session, ``on_connection`` on an AUTOCOMMIT
connection); the researcher's endpoints take a session per request (``DB``). And the
researcher token check."""

from __future__ import annotations

import asyncio
import secrets
from collections.abc import AsyncIterator, Callable
from typing import Annotated, TypeVar

from fastapi import Depends, HTTPException, Request
from sqlalchemy import Connection
from sqlmodel import Session
from starlette.datastructures import State

T = TypeVar("T")


async def get_db(request: Request) -> AsyncIterator[Session]:
    # An async dependency on purpose: its clean-up (closing the session, which hands the
    # connection back to the pool) runs on the event loop. A sync one needs a thread-pool
    # slot to close, and under load every slot can be waiting for a pooled connection that
    # only such a close would free - a deadlock that ends in pool time-outs.
    session = Session(request.app.state.engine)
    try:
        yield session
    finally:
        session.close()


DB = Annotated[Session, Depends(get_db)]


def token_from(request: Request) -> str | None:
    header = request.headers.get("authorization", "")
    if header.lower().startswith("bearer "):
        return header[7:].strip()
    return request.query_params.get("token")


def require_researcher(request: Request) -> None:
    """Researcher endpoints: ``Authorization: Bearer TOKEN`` or ``?token=TOKEN``."""
    given = token_from(request)
    if not given:
        raise HTTPException(401, "researcher token required (Authorization: Bearer TOKEN, or ?token=TOKEN)",
                            headers={"WWW-Authenticate": "Bearer"})
    if not secrets.compare_digest(given.encode(), request.app.state.settings.token.encode()):
        raise HTTPException(403, "wrong researcher token")


Researcher = Depends(require_researcher)


# No dependency looks up the participant: a dependency that queries holds a pooled
# connection while its request waits for a thread to run the endpoint (see get_db).


def releases_db(endpoint):
    """Close the request's session as soon as the endpoint has its answer, not after the
    response is sent: under load, hundreds of finished requests waiting to be written out
    would otherwise each hold a pooled connection."""
    import functools

    @functools.wraps(endpoint)
    def wrapper(*args, **kwargs):
        try:
            return endpoint(*args, **kwargs)
        finally:
            db = kwargs.get("db")
            if db is not None:
                db.close()

    return wrapper


async def on_session(request: Request, work: Callable[[Session], T]) -> T:
    """The participant endpoints' path: run ``work(session)`` on the app's database threads with
    a session of its own, closed there as soon as it has its answer (one thread hop; no
    dependency with clean-up, whose exit stack costs more than the work of a small request).
    The session does not expire what it committed, so building the answer after a commit reads
    nothing again."""
    engine = request.app.state.engine

    def run() -> T:
        with Session(engine, expire_on_commit=False) as session:
            return work(session)

    return await asyncio.get_running_loop().run_in_executor(request.app.state.db_executor, run)


async def on_connection(request: Request, work: Callable[[Connection], T]) -> T:
    return await run_on_connection(request.app.state, work)


async def run_on_connection(app_state: State, work: Callable[[Connection], T]) -> T:
    """The trial requests' path (four per answer): run ``work(conn)`` on the app's database
    threads on a pooled AUTOCOMMIT connection, handed back as soon as it has its answer. No ORM
    session and no dependency with clean-up: one thread hop per request, and on PostgreSQL one
    round trip per statement (each of study.trials' writes is one atomic UPDATE)."""
    engine = app_state.autocommit_engine

    def run() -> T:
        with engine.connect() as conn:
            return work(conn)

    return await asyncio.get_running_loop().run_in_executor(app_state.db_executor, run)
