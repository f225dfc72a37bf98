"""The answer path stays cheap: the statements each request sends to the real database
(SQLite and PostgreSQL), counted with SQLAlchemy's cursor events on the app's engines. An
answer cycle (GET trial, play, pause, answer) is six statements, none of them BEGIN or COMMIT
(every trial request runs in AUTOCOMMIT: each write is one atomic UPDATE), and reading the
current trial writes nothing. The per-participant requests are bounded too."""

from __future__ import annotations

import json
from contextlib import contextmanager

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import event
from sqlmodel import Session, select
from study_helpers import catalogue_without_videos, fast_study, watched

from app.api import create_app
from app.api.trial_fast_path import TrialFastPath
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


def _script(client, engine) -> list[tuple[int, str, object]]:
    """One participant's trial requests, the refused and malformed ones among them; every
    answer as (status, content type, JSON with the participant's ids blanked)."""
    pid = client.post("/api/studies/paper/sessions", json={}).json()["participant_id"]
    out = []

    def record(response):
        text = response.text.replace(pid, "PID")
        for trial_id in seen:
            text = text.replace(trial_id, "TID")
        out.append((response.status_code, response.headers["content-type"], json.loads(text)))

    seen: list[str] = []
    record(client.get(f"/api/sessions/{pid}/trial"))  # before consent: 409
    client.post(f"/api/sessions/{pid}/consent")
    with Session(engine) as s:
        seen.extend(s.exec(select(Trial.id).where(Trial.participant_id == pid)))
    trial = client.get(f"/api/sessions/{pid}/trial").json()
    url = f"/api/sessions/{pid}/trials/{trial['trial_id']}"
    record(client.get(f"/api/sessions/{pid}/trial"))
    record(client.post(f"{url}/pause", json={"t_pause": 1.0}))  # no play yet: stored, flagged
    record(client.post(f"{url}/play"))  # after the pause: 409
    record(client.post(f"{url}/pause", json={"t_pause": 2.0}))  # another pause: 409
    record(client.post(f"{url}/pause", json={"t_pause": "soon"}))  # 422 from the route
    record(client.post(f"{url}/pause", content=b"{", headers={"content-type": "application/json"}))
    record(client.post(f"{url}/answer", json={"paused": True, "guess": "purple"}))  # 422 (service)
    record(client.post(f"{url}/answer", json={"paused": True, "guess": trial["choices"][0], "extra": 1}))
    record(client.post(f"{url}/answer", json={"paused": True, "guess": trial["choices"][0]}))
    record(client.post(f"{url}/answer", json={"paused": True, "guess": trial["choices"][0]}))  # repeated
    record(client.get(f"/api/sessions/{pid}/trial"))
    record(client.post(f"/api/sessions/{pid}/trials/{'x' * 65}/play"))  # longer than an id: 422
    record(client.post(f"/api/sessions/{pid}/trials/unknown/play"))  # 404
    record(client.get(f"/api/sessions/{'y' * 20}/trial"))  # 404
    record(client.put(f"{url}/play"))  # 405
    return out


def test_the_trial_fast_path_answers_as_the_routes_do(api_settings_for):
    """app.api.trial_fast_path answers the trial requests in front of FastAPI; the same app
    without it (the routes alone) must give every request the same status, type and body."""
    settings = api_settings_for("fast-path-token")
    fast = create_app(settings)
    catalogue_without_videos(fast.state.engine, fast_study(), settings.clips_dir, duration=4.0)
    routes_only = create_app(settings)
    assert any(m.cls is TrialFastPath for m in routes_only.user_middleware)
    routes_only.user_middleware = [m for m in routes_only.user_middleware if m.cls is not TrialFastPath]
    with TestClient(fast) as via_fast_path, TestClient(routes_only) as via_routes:
        got = _script(via_fast_path, fast.state.engine)
        expected = _script(via_routes, routes_only.state.engine)
    fast.state.engine.dispose()
    routes_only.state.engine.dispose()
    assert [status for status, _, _ in got] == [409, 200, 200, 409, 409, 422, 422, 422, 422, 200, 200, 200, 422,
                                                404, 404, 405]
    assert got == expected
