"""Participant endpoints: no token. Nothing here reveals planner, viewpoint or goal."""

from __future__ import annotations

import math
import os
import time
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Path, Request
from sqlmodel import Session
from starlette.responses import FileResponse

from app.api.deps import on_connection, on_session, require_researcher
from app.api.schemas import (
    AnswerRequest,
    AnswerResult,
    PauseRequest,
    PauseResult,
    PlayResult,
    QuestionnaireRequest,
    SessionRequest,
    SessionState,
    StudyInfo,
    TrialInfo,
    error_responses,
)
from study import service, trials
from study.service import ServiceError

# Every endpoint here may answer 404 (unknown id), 409 (wrong stage), 413 and 422.
router = APIRouter(prefix="/api", tags=["participant"], responses=error_responses(404, 409, 413, 422))
Slug = Annotated[str, Path(max_length=64, pattern=r"^[a-z0-9][a-z0-9_-]*$")]
OpaqueId = Annotated[str, Path(max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")]
VIDEO_TYPES = {"video/mp4": {"schema": {"type": "string", "format": "binary"}},
               "video/webm": {"schema": {"type": "string", "format": "binary"}}}
VIDEO_RESPONSES: dict[int | str, dict[str, Any]] = {200: {"content": VIDEO_TYPES, "description": "the clip"},
                   206: {"content": VIDEO_TYPES, "description": "the requested byte range of the clip"}}


# The trial endpoints are the hot path (four requests per answer): each runs its database work
# in one thread-pool hop on a plain connection (see deps.on_connection). They come first: the
# router tries its routes in order, and every route tried costs a match.
@router.get("/sessions/{participant_id}/trial", response_model=TrialInfo)
async def current_trial(participant_id: OpaqueId, request: Request):
    return await on_connection(request, lambda conn: trials.current_trial(conn, participant_id))


@router.post("/sessions/{participant_id}/trials/{trial_id}/play", response_model=PlayResult)
async def play(participant_id: OpaqueId, trial_id: OpaqueId, request: Request):
    """Playback starts now (the page plays the video once this is stored); a second call is a second viewing."""
    return await on_connection(request, lambda conn: trials.play(conn, participant_id, trial_id))


@router.post("/sessions/{participant_id}/trials/{trial_id}/pause", response_model=PauseResult)
async def pause(participant_id: OpaqueId, trial_id: OpaqueId, body: PauseRequest, request: Request):
    """The pause, at the video's media time: final, and stored before the answer."""
    return await on_connection(request, lambda conn: trials.pause(conn, participant_id, trial_id, body.t_pause))


@router.post("/sessions/{participant_id}/trials/{trial_id}/answer", response_model=AnswerResult)
async def answer(participant_id: OpaqueId, trial_id: OpaqueId, body: AnswerRequest, request: Request):
    return await on_connection(request, lambda conn: trials.answer(conn, participant_id, trial_id, body.paused,
                                                                   body.t_pause, body.guess, body.reaction_time_ms))


@router.get("/studies/{slug}", response_model=StudyInfo)
async def study_info(slug: Slug, request: Request):
    return await on_session(request, lambda db: service.definition_of(service.get_study(db, slug)).public())


def _limit_new_sessions(request: Request) -> None:
    """A new session costs a row: one client may start only so many (settings.session_rate_limit)."""
    limiter = request.app.state.session_limiter
    if limiter is None:
        return
    strategy, item = limiter
    client = request.client.host if request.client else "unknown"
    if not strategy.hit(item, "sessions", client):
        wait = max(1, math.ceil(strategy.get_window_stats(item, "sessions", client).reset_time - time.time()))
        raise ServiceError("rate_limited", f"too many new sessions from this address ({item}); try again in "
                                           f"{wait} s", retry_after=wait)


SIMULATED_HEADER = "X-Legible-Simulated"


def _simulated(request: Request) -> bool:
    """A model participant (``legible study simulate``) says so with ``X-Legible-Simulated: 1``
    and the researcher token (``Authorization: Bearer TOKEN``): nobody else can mark a session
    as simulated (401/403), so a person can never take themselves out of the human aggregates.
    Token holders' simulated sessions skip the per-address limit on new sessions."""
    if request.headers.get(SIMULATED_HEADER, "").strip().lower() not in ("1", "true", "yes"):
        return False
    require_researcher(request)
    return True


@router.post("/studies/{slug}/sessions", response_model=SessionState, responses=error_responses(401, 403, 429))
async def start_session(slug: Slug, body: SessionRequest, request: Request):
    """Start or resume: by the participant id the page stored, or a Prolific participant by
    their own SESSION_ID (anyone else with their PROLIFIC_PID: 409). A new session with the
    header ``X-Legible-Simulated: 1`` and the researcher token is a model participant's."""
    simulated = _simulated(request)

    def work(db: Session) -> dict[str, Any]:
        study = service.get_study(db, slug)
        participant = service.start_session(
            db, study, participant_id=body.participant_id, prolific_pid=body.PROLIFIC_PID,
            prolific_study_id=body.STUDY_ID, prolific_session_id=body.SESSION_ID,
            user_agent=request.headers.get("user-agent", ""),
            before_create=None if simulated else (lambda: _limit_new_sessions(request)), simulated=simulated)
        return service.state(db, participant, study)

    return await on_session(request, work)


@router.get("/sessions/{participant_id}", response_model=SessionState)
async def session_state(participant_id: OpaqueId, request: Request):
    return await on_session(request, lambda db: service.state(db, service.get_participant(db, participant_id)))


@router.post("/sessions/{participant_id}/consent", response_model=SessionState)
async def give_consent(participant_id: OpaqueId, request: Request):
    """Consent: the participant's sequence number (counterbalancing), order and trials are made now."""
    color_bit = request.app.state.settings.color_bit

    def work(db: Session) -> dict[str, Any]:
        participant = service.get_participant(db, participant_id)
        study = service.study_of(db, participant)
        service.consent(db, participant, color_bit(study.slug), study)
        return service.state(db, participant, study)

    return await on_session(request, work)


@router.post("/sessions/{participant_id}/questionnaire", response_model=SessionState)
async def questionnaire(participant_id: OpaqueId, body: QuestionnaireRequest, request: Request):
    def work(db: Session) -> dict[str, Any]:
        participant = service.get_participant(db, participant_id)
        study = service.study_of(db, participant)
        service.submit_questionnaire(db, participant, body.answers, study)
        return service.state(db, participant, study)

    return await on_session(request, work)


@router.post("/sessions/{participant_id}/complete", response_model=SessionState)
async def complete(participant_id: OpaqueId, request: Request):
    """Commits the completion; only then does the page redirect to the completion URL."""
    def work(db: Session) -> dict[str, Any]:
        participant = service.get_participant(db, participant_id)
        return service.complete(db, participant)

    return await on_session(request, work)


class NeutralFileResponse(FileResponse):
    """A file with no Last-Modified or ETag: a clip's render time would tell its build order."""

    def set_stat_headers(self, stat_result: os.stat_result) -> None:
        self.headers.setdefault("content-length", str(stat_result.st_size))


def _video(request: Request, filename: str, media_type: str) -> NeutralFileResponse:
    path = request.app.state.settings.clips_dir / filename
    if not path.is_file():
        raise HTTPException(404, "unknown clip id")
    return NeutralFileResponse(path, media_type=media_type,
                               headers={"Cache-Control": "private, max-age=3600", "X-Content-Type-Options": "nosniff"})


@router.get("/sessions/{participant_id}/trials/{trial_id}/video", response_class=NeutralFileResponse,
            responses=VIDEO_RESPONSES)
async def trial_video(participant_id: OpaqueId, trial_id: OpaqueId, request: Request):
    """The trial's clip in this participant's colour version."""
    clip = await on_connection(request, lambda conn: trials.trial_video(conn, participant_id, trial_id))
    return _video(request, clip.file.filename, clip.media_type)


@router.get("/clips/{clip_id}", response_class=NeutralFileResponse, responses=VIDEO_RESPONSES)
async def clip_video(clip_id: OpaqueId, request: Request):
    """A clip by its opaque id."""
    clip = await on_connection(request, lambda conn: trials.clip_by_id(conn, clip_id))
    return _video(request, clip.file.filename, clip.media_type)
