"""Model participants through a real server on loopback (uvicorn in a child process, SQLite and
PostgreSQL, a real rendered catalogue of a small study): six complete with no error, in real
time, each on its own Latin-square row; their answers are the model's decisions; the CSV marks
them simulated; the human aggregates leave them out; nobody without the token can mark a session
as simulated."""

import asyncio
import csv
import io
import os

import httpx
import numpy as np
import pytest
from sqlmodel import Session, select
from study_helpers import (
    POSTGRES_URL,
    drop_schema,
    fast_study,
    free_port,
    new_schema,
    postgres_unavailable,
    start_server,
    straight_planners,
    watched,
)

from app.simulate import simulate
from study.clip_motions import build_catalogue_with_motions
from study.db import make_engine
from study.design import study_order, williams_rows
from study.model_observer import ObserverConfig
from study.models import Clip, Participant, Trial

CLIP_SECONDS = 1.0
TOKEN = "tok-simulate"
PARTICIPANTS = 6
CHROMIUM = "/usr/bin/chromium"


@pytest.fixture(params=["sqlite", "postgresql"])
def database(request, tmp_path):
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'study.db'}", ""
        return
    reason = postgres_unavailable()
    if reason:
        pytest.skip(reason)
    schema = new_schema()
    yield POSTGRES_URL, schema
    drop_schema(schema)


def _human_session(base: str, slug: str, engine) -> str:
    """A person (no header, no token) through the same API; each clip watched to its end, the
    goal named (looked up with the token: this person must pass the attention check)."""
    with httpx.Client(base_url=base, timeout=30) as client:
        pid = client.post(f"/api/studies/{slug}/sessions", json={}).json()["participant_id"]
        assert client.post(f"/api/sessions/{pid}/consent").json()["stage"] == "trials"
        while client.get(f"/api/sessions/{pid}").json()["stage"] == "trials":
            trial = client.get(f"/api/sessions/{pid}/trial").json()
            client.post(f"/api/sessions/{pid}/trials/{trial['trial_id']}/play").raise_for_status()
            watched(engine, trial["trial_id"], CLIP_SECONDS + 1)
            goal = client.get(f"/api/researcher/sessions/{pid}/trials/{trial['trial_id']}/stimulus",
                              headers={"Authorization": f"Bearer {TOKEN}"}).json()["goal_color"]
            client.post(f"/api/sessions/{pid}/trials/{trial['trial_id']}/answer",
                        json={"paused": False, "guess": goal}).raise_for_status()
        assert client.post(f"/api/sessions/{pid}/questionnaire", json={"answers": {}}).json()["stage"] == "complete"
        assert client.post(f"/api/sessions/{pid}/complete").json()["stage"] == "done"
    return pid


def _dashboard_shows_both(base: str, models: dict) -> None:
    """The dashboard (real Chromium) draws the people's bars and the model's series apart."""
    sync_api = pytest.importorskip("playwright.sync_api", reason="the playwright package is not installed")
    if not os.access(CHROMIUM, os.X_OK):
        pytest.skip(f"Chromium is not installed at {CHROMIUM}")
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
        page = browser.new_page()
        page.goto(f"{base}/researcher?token={TOKEN}")
        page.wait_for_selector("#chart polygon[data-simulated-mean]")
        bars = page.eval_on_selector_all("#chart rect[data-mean]", "els => els.length")
        marks = page.eval_on_selector_all(
            "#chart polygon[data-simulated-mean]",
            "els => els.map(e => [e.dataset.simulatedPlanner, e.dataset.simulatedViewpoint, +e.dataset.simulatedMean])")
        assert bars == 4  # the one person's four conditions
        expected = [(c["planner"], c["viewpoint"], c["mean"]) for c in models["conditions"]]
        assert [(a, b, pytest.approx(m)) for a, b, m in marks] == expected
        assert page.locator("#simulated tbody tr").count() == 4
        assert f"{PARTICIPANTS} model participants" in page.text_content("#simulated")
        assert f"Not counted here: {PARTICIPANTS} model participants" in page.text_content("#progress")
        browser.close()


def test_model_participants_take_the_study(tmp_path, database):
    url, schema = database
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    engine = make_engine(url, schema or None)
    definition = fast_study(slug="pilot", planners=("expert", "sac"), scenarios=fast_study().scenarios[:2],
                            clip_seconds=CLIP_SECONDS, arrival_seconds=CLIP_SECONDS)
    # every planner is played by the straight reach here, so no clip can pass the legibility-gap check
    build_catalogue_with_motions(engine, definition, tmp_path / "clips", planners=straight_planners(CLIP_SECONDS),
                                 allow_weak=True)
    server = start_server(tmp_path, port, TOKEN, url, schema)
    try:
        # Marking a session simulated needs the token.
        forged = httpx.post(f"{base}/api/studies/pilot/sessions", json={}, headers={"X-Legible-Simulated": "1"})
        assert forged.status_code == 401
        forged = httpx.post(f"{base}/api/studies/pilot/sessions", json={},
                            headers={"X-Legible-Simulated": "1", "Authorization": "Bearer wrong"})
        assert forged.status_code == 403
        human = _human_session(base, "pilot", engine)

        report = asyncio.run(simulate(base, TOKEN, definition, PARTICIPANTS, seed=5,
                                      config=ObserverConfig(lapse_rate=0.2)))
        assert [p.error for p in report.participants] == [None] * PARTICIPANTS
        assert report.completed == PARTICIPANTS and report.warnings == []
        # Real time: each participant took at least as long as its clips played (up to its pauses).
        for p in report.participants:
            assert p.seconds >= sum(d["t_pause"] if d["paused"] else CLIP_SECONDS for d in p.decisions)

        with Session(engine) as session:
            people = {p.id: p for p in session.exec(select(Participant))}
            simulated = {p.id: p for p in people.values() if p.simulated}
            assert set(simulated) == {p.participant_id for p in report.participants} and human not in simulated
            assert all(p.completed_at is not None for p in simulated.values())
            # Counterbalanced like people: distinct numbers after the human's, each on its Latin-square row.
            assert sorted(p.sequence for p in simulated.values()) == list(range(1, PARTICIPANTS + 1))
            # ... in participant order (consents take turns), so a seed gives the same study every time.
            assert {p.participant_id: p.index + 1 for p in report.participants} == {
                pid: person.sequence for pid, person in simulated.items()}
            slots = definition.slots()
            rows = williams_rows(len(slots))
            used = []
            for p in simulated.values():
                main = session.exec(select(Clip).join(Trial, Trial.clip_id == Clip.id).where(
                    Trial.participant_id == p.id, Trial.role == "main").order_by(Trial.position)).all()
                expected = [slots[i][:2] for i in study_order(len(slots), p.sequence, "latin_square", definition.seed)]
                assert [(c.planner, c.viewpoint) for c in main] == expected
                used.append(rows.index(study_order(len(slots), p.sequence, "latin_square", definition.seed)))
            counts = np.bincount(used, minlength=len(rows))
            assert counts.max() - counts.min() <= 1
            # What was stored is what the model decided, in real time (nothing flagged implausible).
            stored = {t.id: t for t in session.exec(select(Trial).where(Trial.participant_id.in_(list(simulated))))}
            decisions = [d for p in report.participants for d in p.decisions]
            assert len(decisions) == len(stored) == PARTICIPANTS * (len(slots) + 2)
            for d in decisions:
                t = stored[d["trial_id"]]
                assert t.answered_at is not None and not t.implausible_timing and t.plays == 1
                assert t.guess == d["guess"] and t.paused == d["paused"]
                assert t.t_pause == pytest.approx(d["t_pause"] if d["paused"] else CLIP_SECONDS, abs=1e-6)
            assert any(d["lapsed"] for d in decisions)

        auth = {"Authorization": f"Bearer {TOKEN}"}
        csv_text = httpx.get(f"{base}/api/researcher/studies/pilot/export.csv", headers=auth).text
        rows_out = list(csv.DictReader(io.StringIO(csv_text)))
        marks = {(r["participant_id"], r["simulated"]) for r in rows_out}
        assert marks == {(human, "0")} | {(pid, "1") for pid in simulated}

        exported = httpx.get(f"{base}/api/researcher/studies/pilot/export.json", headers=auth, timeout=30).json()
        assert {t["simulated"] for t in exported["trials"]} == {True, False}
        assert exported["results"]["population"] == "human"
        assert exported["results_simulated"]["progress"]["participants"] == PARTICIPANTS

        def results(population=None):
            params = {"participants": population} if population else {}
            return httpx.get(f"{base}/api/researcher/studies/pilot/results", headers=auth, params=params,
                             timeout=30).json()

        people_only, models, everyone = results(), results("simulated"), results("all")
        assert people_only["population"] == "human"
        assert sum(c["n"] for c in people_only["conditions"]) == len(slots)  # the one person's trials only
        assert [p["participant_id"] for p in people_only["participants"]] == [human]
        # Model participants who lapse on the attention check are left out like people (the
        # lapse rate here is high on purpose; which trial a lapse hits depends on the order the
        # concurrent consents took, so count the ones that passed).
        counted_models = sum(p["exclusion"] is None for p in models["participants"])
        assert counted_models >= 1 and all(p["exclusion"] in (None, "failed the attention check")
                                           for p in models["participants"])
        assert sum(c["n"] for c in models["conditions"]) == counted_models * len(slots)
        assert sum(c["n"] for c in everyone["conditions"]) == (counted_models + 1) * len(slots)
        assert people_only["populations"] == {"human": 1, "simulated": PARTICIPANTS}
        assert httpx.get(f"{base}/api/researcher/studies/pilot/results", headers=auth,
                         params={"participants": "robots"}).status_code == 422
        # The trial-to-clip lookup is the researcher's: no token, no answer.
        some = decisions[0]
        owner = next(p.participant_id for p in report.participants if some in p.decisions)
        path = f"{base}/api/researcher/sessions/{owner}/trials/{some['trial_id']}/stimulus"
        assert httpx.get(path).status_code == 401
        assert httpx.get(path, headers=auth).json()["clip_id"] == some["clip_id"]
        if not schema:
            _dashboard_shows_both(base, models)
    finally:
        server.kill()
        server.wait(10)
        engine.dispose()


STUDY_FILE = """
[study]
slug = "pilot-cli"
[design]
planners = ["straight"]
viewpoints = ["side", "top"]
[[design.scenarios]]  # the default study's near-and-far scene: passes the clip checks in both views
goal = [0.62, 0.06, 0.01]
distraction = [0.44, -0.08, 0.01]
[render]
width = 160
height = 128
fps = 5
"""


def test_simulate_command(tmp_path):
    """`legible study simulate` against a served study file: fetches the clips' motions from the
    server, reads the token from the data directory, logs, prints the prediction."""
    import subprocess
    import sys

    from study.definition import load_study

    study_file = tmp_path / "pilot.toml"
    study_file.write_text(STUDY_FILE)
    definition = load_study(study_file)
    url = f"sqlite:///{tmp_path / 'study.db'}"
    engine = make_engine(url)
    build_catalogue_with_motions(engine, definition, tmp_path / "clips")  # the shipped straight planner, as `legible serve`
    (tmp_path / "token").write_text(TOKEN + "\n")
    port = free_port()
    server = start_server(tmp_path, port, TOKEN, url)
    try:
        done = subprocess.run([sys.executable, "-m", "app.cli", "study", "simulate", "--participants", "3",
                               "--url", f"http://127.0.0.1:{port}", "--study", str(study_file),
                               "--data-dir", str(tmp_path), "--seed", "1"],
                              capture_output=True, text=True, timeout=120, env={**os.environ, "COLUMNS": "200"})
        assert done.returncode == 0, done.stdout + done.stderr
        assert "3 of 3 model participants completed" in done.stdout and "warning" not in done.stdout
        assert "Predicted score per condition" in done.stdout and "straight" in done.stdout
        log = (tmp_path / "simulate.log").read_text()
        assert "trials 6/6" in log and "3 of 3 completed" in log
        with Session(engine) as session:
            people = session.exec(select(Participant)).all()
            assert len(people) == 3 and all(p.simulated and p.completed_at is not None for p in people)
        wrong = subprocess.run([sys.executable, "-m", "app.cli", "study", "simulate", "--participants", "1",
                                "--url", f"http://127.0.0.1:{port}", "--study", str(study_file), "--token", "nope",
                                "--data-dir", str(tmp_path / "elsewhere")],
                               capture_output=True, text=True, timeout=120, env={**os.environ, "COLUMNS": "200"})
        assert wrong.returncode == 1 and "403 wrong researcher token" in wrong.stdout
    finally:
        server.kill()
        server.wait(10)
        engine.dispose()
