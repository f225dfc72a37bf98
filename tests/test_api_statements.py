"""The answer path stays cheap: the statements each request sends to the real database
(SQLite and PostgreSQL), counted with SQLAlchemy's cursor events on the app's engines. An
answer cycle (GET trial, play, pause, answer) is six statements, none of them BEGIN or COMMIT
(every trial request runs in AUTOCOMMIT: each write is one atomic UPDATE), and reading the
current trial writes nothing. The per-participant requests are bounded too."""

from __future__ import annotations

from contextlib import contextmanager

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import event
from sqlmodel import Session, select
from study_helpers import catalogue_without_videos, fast_study, watched

from app.api import create_app
from study.models import Trial

WRITES = ("INSERT", "UPDATE", "DELETE")


class StatementLog:
    """Every statement either of the app's engines sends, with whether its connection was in
    autocommit (the driver's own flag: no BEGIN, no COMMIT)."""

    def __init__(self, app):
        self.seen: list[tuple[str, bool]] = []
        for engine in (app.state.engine, app.state.autocommit_engine):
            event.listen(engine, "before_cursor_execute", self._record)

    def _record(self, conn, _cursor, statement, _parameters, _context, _executemany) -> None:
        dbapi = conn.connection.dbapi_connection
        autocommit = dbapi.isolation_level is None if conn.dialect.name == "sqlite" else bool(dbapi.autocommit)
        self.seen.append((" ".join(statement.split()), autocommit))

    @contextmanager
    def during(self):
        start = len(self.seen)
        got: list[tuple[str, bool]] = []
        yield got
        got.extend(self.seen[start:])


def kinds(statements) -> list[str]:
    return [sql.split(" ", 1)[0].upper() for sql, _ in statements]


@pytest.fixture
def client(api_settings_for):
    settings = api_settings_for("statements-token")
    app = create_app(settings)
    catalogue_without_videos(app.state.engine, fast_study(), settings.clips_dir, duration=4.0)
    with TestClient(app) as c:
        c.log = StatementLog(app)
        c.engine = app.state.engine
        yield c
    app.state.engine.dispose()


def test_an_answer_cycle_is_six_autocommit_statements(client):
    client.post("/api/studies/paper/sessions", json={})  # the first reads the study's clips, once per process
    with client.log.during() as per_session:
        pid = client.post("/api/studies/paper/sessions", json={}).json()["participant_id"]
    with client.log.during() as per_consent:
        assert client.post(f"/api/sessions/{pid}/consent").status_code == 200
    for _ in range(2):  # the practice trial and the first study trial
        with client.log.during() as trial_read:
            trial = client.get(f"/api/sessions/{pid}/trial").json()
        url = f"/api/sessions/{pid}/trials/{trial['trial_id']}"
        with client.log.during() as play:
            assert client.post(f"{url}/play").status_code == 200
        watched(client.engine, trial["trial_id"], 1.2)
        with client.log.during() as pause:
            assert client.post(f"{url}/pause", json={"t_pause": 1.0}).status_code == 200
        with client.log.during() as answer:
            assert client.post(f"{url}/answer", json={"paused": True, "guess": trial["choices"][0]}).status_code == 200
        assert kinds(trial_read) == ["SELECT"]  # one query, and it writes nothing
        assert kinds(play) == ["UPDATE"]  # every check is inside the UPDATE
        assert kinds(pause) == ["SELECT", "UPDATE"]
        assert kinds(answer) == ["SELECT", "UPDATE"]
        assert all(autocommit for _, autocommit in trial_read + play + pause + answer)
    # What a participant costs once, spread over their answers.
    assert kinds(per_session) == ["SELECT", "INSERT", "SELECT"]  # the study, the participant, the active clip ids
    assert len(per_consent) == 8, per_consent
    assert sum(kind in WRITES for kind in kinds(per_consent)) == 4  # claim, number, order, the trials' one INSERT


def test_refused_requests_still_say_why(client):
    """The cheaper play (no read before its UPDATE) refuses what it refused before, with the same words."""
    pid = client.post("/api/studies/paper/sessions", json={}).json()["participant_id"]
    unconsented = client.post(f"/api/sessions/{pid}/trials/nope/play")
    assert unconsented.status_code == 404 and "unknown trial id" in unconsented.json()["detail"]
    assert client.post("/api/sessions/nobody/trials/nope/play").json()["detail"].startswith("unknown participant id")
    client.post(f"/api/sessions/{pid}/consent")
    first = client.get(f"/api/sessions/{pid}/trial").json()
    url = f"/api/sessions/{pid}/trials/{first['trial_id']}"
    client.post(f"{url}/play")
    watched(client.engine, first["trial_id"], 1.2)
    client.post(f"{url}/pause", json={"t_pause": 1.0})
    paused = client.post(f"{url}/play")
    assert paused.status_code == 409 and "pause is final" in paused.json()["detail"]
    # A later trial before this one is answered: out of order.
    with Session(client.engine) as s:
        later = s.exec(select(Trial).where(Trial.participant_id == pid, Trial.position == 2)).one()
    early = client.post(f"/api/sessions/{pid}/trials/{later.id}/play")
    assert early.status_code == 409 and "earlier trials first" in early.json()["detail"]
