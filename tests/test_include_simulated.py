"""The study file's ``include_simulated``: model participants are left out of the aggregates by
default, counted with the people when the file says so, and a request's ?participants= still
picks explicitly. Two studies on one server (the app on both databases), one person and one
model participant in each."""

import pytest
from fastapi.testclient import TestClient
from sqlmodel import Session
from study_helpers import catalogue_without_videos, fast_study, watched

from app.api import create_app
from study.definition import StudyDefinitionError, parse_study
from study.models import Clip, Trial

TOKEN = "include-simulated"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture
def client(api_settings_for):
    settings = api_settings_for(TOKEN)
    app = create_app(settings)
    for slug, include in (("people-only", False), ("with-models", True)):
        catalogue_without_videos(app.state.engine, fast_study(slug=slug, planners=("expert",), viewpoints=("side",),
                                                              include_simulated=include), settings.clips_dir)
    with TestClient(app) as c:
        c.engine = app.state.engine
        yield c
    app.state.engine.dispose()


def take_study(client, slug: str, simulated: bool, t_pause: float) -> str:
    """One participant through every trial: the goal named, paused at ``t_pause`` (so one
    population's scores differ from the other's)."""
    headers = {**AUTH, "X-Legible-Simulated": "1"} if simulated else {}
    pid = client.post(f"/api/studies/{slug}/sessions", json={}, headers=headers).json()["participant_id"]
    client.post(f"/api/sessions/{pid}/consent")
    while (response := client.get(f"/api/sessions/{pid}/trial")).status_code == 200:
        trial = response.json()
        with Session(client.engine) as s:
            clip = s.get(Clip, s.get(Trial, trial["trial_id"]).clip_id)
        base = f"/api/sessions/{pid}/trials/{trial['trial_id']}"
        client.post(f"{base}/play")
        watched(client.engine, trial["trial_id"], t_pause + 0.1)
        client.post(f"{base}/pause", json={"t_pause": t_pause})
        client.post(f"{base}/answer", json={"paused": True, "guess": clip.goal_color})
    client.post(f"/api/sessions/{pid}/questionnaire", json={"answers": {}})
    assert client.post(f"/api/sessions/{pid}/complete").json()["stage"] == "done"
    return pid


def test_the_study_file_decides_whether_model_participants_are_counted(client):
    for slug in ("people-only", "with-models"):
        take_study(client, slug, simulated=False, t_pause=1.0)  # score 0.75 on a 4 s clip
        take_study(client, slug, simulated=True, t_pause=3.0)  # score 0.25

    def cell(slug: str, **params) -> tuple[int, float, str]:
        result = client.get(f"/api/researcher/studies/{slug}/results", headers=AUTH, params=params).json()
        (condition,) = result["conditions"]
        return condition["n"], round(condition["mean"], 6), result["population"]

    # Default: people only.
    assert cell("people-only") == (1, 0.75, "human")
    # include_simulated = true: people and model participants together.
    assert cell("with-models") == (2, 0.5, "all")
    # A request still picks explicitly, either way.
    assert cell("with-models", participants="human") == (1, 0.75, "human")
    assert cell("people-only", participants="all") == (2, 0.5, "all")
    assert cell("people-only", participants="simulated") == (1, 0.25, "simulated")
    exported = client.get("/api/researcher/studies/with-models/export.json", headers=AUTH).json()
    assert exported["results"]["population"] == "all" and exported["results"]["counting"]["include_simulated"] is True
    listing = {s["slug"]: s for s in client.get("/api/researcher/studies", headers=AUTH).json()}
    assert listing["people-only"]["counted"] == 1 and listing["with-models"]["counted"] == 2


def test_include_simulated_is_read_from_the_study_file():
    base = {"study": {"slug": "s"}, "design": {"scenarios": [{"goal": [0.6, 0.1, 0.01], "distraction": [0.5, -0.1, 0.01]}]}}
    assert parse_study(base).include_simulated is False
    assert parse_study({**base, "study": {"slug": "s", "include_simulated": True}}).include_simulated is True
    with pytest.raises(StudyDefinitionError, match="include_simulated must be true or false"):
        parse_study({**base, "study": {"slug": "s", "include_simulated": "yes"}})
