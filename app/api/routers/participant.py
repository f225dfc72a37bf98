"""Participant endpoints: no token. Nothing here reveals planner, viewpoint or goal."""

from __future__ import annotations

import os
from typing import Annotated

from fastapi import APIRouter, HTTPException, Path, Request
from starlette.responses import FileResponse

from app.api.deps import DB, releases_db
from app.api.schemas import (AnswerRequest, AnswerResult, QuestionnaireRequest, SessionRequest, SessionState,
                             StudyInfo, TrialInfo)
from study import service
from study.models import Clip

router = APIRouter(prefix="/api", tags=["participant"])
Slug = Annotated[str, Path(max_length=64, pattern=r"^[a-z0-9][a-z0-9_-]*$")]
OpaqueId = Annotated[str, Path(max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")]


@router.get("/studies/{slug}", response_model=StudyInfo)
@releases_db
def study_info(slug: Slug, db: DB):
    return service.definition_of(service.get_study(db, slug)).public()


@router.post("/studies/{slug}/sessions", response_model=SessionState)
@releases_db
def start_session(slug: Slug, body: SessionRequest, db: DB, request: Request):
    """Start or resume: by the participant id the page stored, or by the Prolific id."""
    participant = service.start_session(
        db, slug, participant_id=body.participant_id, prolific_pid=body.PROLIFIC_PID,
        prolific_study_id=body.STUDY_ID, prolific_session_id=body.SESSION_ID,
        user_agent=request.headers.get("user-agent", ""))
    return service.state(db, participant)


@router.get("/sessions/{participant_id}", response_model=SessionState)
@releases_db
def session_state(participant_id: OpaqueId, db: DB):
    participant = service.get_participant(db, participant_id)
    return service.state(db, participant)


@router.post("/sessions/{participant_id}/consent", response_model=SessionState)
@releases_db
def give_consent(participant_id: OpaqueId, db: DB):
    participant = service.get_participant(db, participant_id)
    service.consent(db, participant)
    return service.state(db, participant)


@router.get("/sessions/{participant_id}/trial", response_model=TrialInfo)
@releases_db
def current_trial(participant_id: OpaqueId, db: DB):
    participant = service.get_participant(db, participant_id)
    return service.current_trial(db, participant)


@router.post("/sessions/{participant_id}/trials/{trial_id}/answer", response_model=AnswerResult)
@releases_db
def answer(participant_id: OpaqueId, trial_id: OpaqueId, body: AnswerRequest, db: DB):
    participant = service.get_participant(db, participant_id)
    return service.answer(db, participant, trial_id, body.paused, body.t_pause, body.guess, body.reaction_time_ms)


@router.post("/sessions/{participant_id}/questionnaire", response_model=SessionState)
@releases_db
def questionnaire(participant_id: OpaqueId, body: QuestionnaireRequest, db: DB):
    participant = service.get_participant(db, participant_id)
    service.submit_questionnaire(db, participant, body.answers)
    return service.state(db, participant)


@router.post("/sessions/{participant_id}/complete", response_model=SessionState)
@releases_db
def complete(participant_id: OpaqueId, db: DB):
    """Commits the completion; only then does the page redirect to the completion URL."""
    participant = service.get_participant(db, participant_id)
    return service.complete(db, participant)


class NeutralFileResponse(FileResponse):
    """A file with no Last-Modified or ETag: a clip's render time would tell its build order."""

    def set_stat_headers(self, stat_result: os.stat_result) -> None:
        self.headers.setdefault("content-length", str(stat_result.st_size))


@router.get("/clips/{clip_id}")
@releases_db
def clip_video(clip_id: OpaqueId, db: DB, request: Request):
    clip = db.get(Clip, clip_id)
    path = request.app.state.settings.clips_dir / clip.filename if clip is not None else None
    if clip is None or not path.is_file():
        raise HTTPException(404, "unknown clip id")
    return NeutralFileResponse(path, media_type=clip.media_type,
                               headers={"Cache-Control": "private, max-age=3600", "X-Content-Type-Options": "nosniff"})
