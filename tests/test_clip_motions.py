"""Each clip keeps the motion it shows, on the server: a real catalogue (the straight planner,
rendered), a real server on loopback. The motion comes back by clip id with the researcher
token only, equals the trajectory the clip was rendered from, and nothing a participant can
reach returns it."""

import json
import stat

import httpx
import numpy as np
import pytest
from sqlmodel import Session, select
from study_helpers import fast_study, free_port, start_server

from planners.base import make_planner
from robot.scenario import Scenario
from study.clip_motions import build_catalogue_with_motions, motion_path, motions_dir
from study.clip_pipeline import study_timed
from study.db import make_engine
from study.definition import load_study
from study.models import Clip

TOKEN = "tok-motions"


@pytest.fixture()
def served(tmp_path):
    definition = fast_study(slug="motions", planners=("straight",), viewpoints=("side", "top"),
                            scenarios=load_study().scenarios[:1], practice=None, attention=None, questionnaire=())
    url = f"sqlite:///{tmp_path / 'study.db'}"
    engine = make_engine(url)
    report, motions = build_catalogue_with_motions(engine, definition, tmp_path / "clips", workers=1, shipped_dir=None)
    assert not report.refused and motions.stored == 2 and motions.missing == []
    port = free_port()
    server = start_server(tmp_path, port, TOKEN, url)
    try:
        yield definition, engine, f"http://127.0.0.1:{port}", tmp_path
    finally:
        server.kill()
        server.wait(10)
        engine.dispose()


def test_the_motion_comes_back_by_clip_id_with_the_token_only(served):
    definition, engine, base, tmp_path = served
    with Session(engine) as session:
        clips = list(session.exec(select(Clip)))
    assert len(clips) == 4  # two motions, each in two colour renderings
    straight = make_planner("straight")
    for clip in clips:
        path = f"{base}/api/researcher/clips/{clip.id}/motion"
        assert httpx.get(path).status_code == 401
        assert httpx.get(path, headers={"Authorization": "Bearer wrong"}).status_code == 403
        body = httpx.get(path, headers={"Authorization": f"Bearer {TOKEN}"}).json()
        assert body["clip_id"] == clip.id and body["motion_id"] == clip.motion_id and body["fps"] == clip.fps
        # The very motion the clip was rendered from: the plan on the study's timing and length.
        expected = study_timed(straight.plan(Scenario.from_dict(json.loads(clip.scenario_json))), definition)
        np.testing.assert_allclose(body["times"], expected.times)
        np.testing.assert_allclose(body["tip_positions"], expected.tip_positions)
        np.testing.assert_allclose(body["joints"], expected.joints)
        assert body["duration"] == pytest.approx(clip.duration) == pytest.approx(definition.clip_seconds)
        assert body["scenario"]["viewpoint"]["name"] == clip.viewpoint
    # Stored owner-only, one file pair per motion.
    folder = motions_dir(tmp_path / "clips")
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    assert sorted(p.name for p in folder.iterdir()) == sorted(f"{c.motion_id}.{ext}" for c in clips
                                                              if c.color_assignment == 0 for ext in ("json", "npz"))
    assert all(stat.S_IMODE(p.stat().st_mode) == 0o600 for p in folder.iterdir())
    # A clip whose motion was never stored says how to get it.
    motion_path(tmp_path / "clips", clips[0]).unlink()
    missing = httpx.get(f"{base}/api/researcher/clips/{clips[0].id}/motion", headers={"Authorization": f"Bearer {TOKEN}"})
    assert missing.status_code == 404 and "legible clips build --force" in missing.json()["detail"]


def test_nothing_a_participant_reaches_returns_the_motion(served):
    definition, engine, base, _ = served
    with Session(engine) as session:
        clips = list(session.exec(select(Clip)))
    seen = []
    with httpx.Client(base_url=base, timeout=30) as client:
        seen.append(client.get(f"/api/studies/{definition.slug}").text)
        state = client.post(f"/api/studies/{definition.slug}/sessions", json={}).json()
        pid = state["participant_id"]
        seen.append(json.dumps(state))
        seen.append(client.post(f"/api/sessions/{pid}/consent").text)
        trial = client.get(f"/api/sessions/{pid}/trial").json()
        seen.append(json.dumps(trial))
        video = client.get(trial["video_url"])
        assert video.status_code == 200 and video.headers["content-type"].startswith("video/")
        seen.append(client.post(f"/api/sessions/{pid}/trials/{trial['trial_id']}/play").text)
        seen.append(client.get(f"/api/sessions/{pid}").text)
        # A motion's name or its folder is not a clip a participant can fetch.
        for name in {c.motion_id for c in clips} | {"motions", "motions%2F" + clips[0].motion_id}:
            assert client.get(f"/api/clips/{name}").status_code in (404, 422)
        schema = client.get("/api/openapi.json").json()
    for text in seen:  # (the study's texts may speak of motion; no answer carries one or names one)
        assert "tip_positions" not in text and '"joints"' not in text
        assert not any(c.motion_id in text for c in clips)
    participant_paths = [path for path in schema["paths"] if not path.startswith("/api/researcher")]
    assert participant_paths and not any("motion" in path for path in participant_paths)
    assert "/api/researcher/clips/{clip_id}/motion" in schema["paths"]


def test_the_catalogue_itself_stores_each_motion_with_its_clips(tmp_path):
    """``build_catalogue`` alone (as ``legible clips build`` and a resumed, interrupted build run
    it) writes every motion it registers: no wrapper around the planners is needed to keep it."""
    from study.catalogue import build_catalogue
    from study.clip_motions import load_motion

    definition = fast_study(slug="motions-alone", planners=("straight",), viewpoints=("side",),
                            scenarios=load_study().scenarios[:1], practice=None, attention=None, questionnaire=())
    engine = make_engine(f"sqlite:///{tmp_path / 'study.db'}")
    report = build_catalogue(engine, definition, tmp_path / "clips", workers=1, shipped_dir=None)
    with Session(engine) as session:
        clips = list(session.exec(select(Clip)))
    assert len(report.built) == len(clips) == 2
    straight = make_planner("straight")
    for clip in clips:
        expected = study_timed(straight.plan(Scenario.from_dict(json.loads(clip.scenario_json))), definition)
        np.testing.assert_allclose(load_motion(tmp_path / "clips", clip).tip_positions, expected.tip_positions)
    engine.dispose()
