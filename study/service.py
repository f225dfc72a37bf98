"""The participant flow and the researcher's views, as plain functions over a database session
(no web framework here; ``app/api`` maps ``ServiceError.kind`` to HTTP status codes).

Stages of a participant: consent -> trials (practice first) -> questionnaire (if the study has
one) -> complete (waiting for the final commit) -> done.
"""

from __future__ import annotations

import json
from functools import lru_cache
from typing import Any

from sqlalchemy import func, update
from sqlalchemy.exc import IntegrityError
from sqlmodel import Session, select

from study import scoring
from study.definition import StudyDefinition, study_from_dict
from study.design import insert_attention, study_order
from study.models import Clip, Participant, Study, Trial, utcnow

MAX_QUESTIONNAIRE_ANSWER = 200


class ServiceError(Exception):
    """A refused request. ``kind``: not_found, conflict, invalid or forbidden."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind, self.message = kind, message


@lru_cache(maxsize=64)
def _definition(text: str) -> StudyDefinition:
    return study_from_dict(json.loads(text))


def definition_of(study: Study) -> StudyDefinition:
    return _definition(study.definition_json)


def get_study(session: Session, slug: str) -> Study:
    study = session.exec(select(Study).where(Study.slug == slug)).first()
    if study is None:
        raise ServiceError("not_found", f"no study called {slug!r}")
    return study


def list_studies(session: Session) -> list[Study]:
    return list(session.exec(select(Study).order_by(Study.id)))


def active_clips(session: Session, study: Study) -> list[Clip]:
    return list(session.exec(select(Clip).where(Clip.study_id == study.id, Clip.active == True)))  # noqa: E712


def get_participant(session: Session, participant_id: str, study: Study | None = None) -> Participant:
    participant = session.get(Participant, participant_id)
    if participant is None or (study is not None and participant.study_id != study.id):
        raise ServiceError("not_found", "unknown participant id (start again from the study link)")
    return participant


def _trials(session: Session, participant: Participant) -> list[Trial]:
    return list(session.exec(select(Trial).where(Trial.participant_id == participant.id).order_by(Trial.position)))


# ---------------------------------------------------------------------- sessions
def _presentation(session: Session, study: Study, sequence: int) -> list[Clip]:
    """The clips participant number ``sequence`` sees, in order: the practice clip, then this
    participant's study clips (each condition on the scenario variant the counterbalancing
    gives it, ``StudyDefinition.participant_clips``) in the order of ``study_order``, with the
    attention check among them. Conditions whose clips are not built are left out."""
    definition = definition_of(study)
    clips = active_clips(session, study)
    built = {(c.planner, c.viewpoint, c.repetition, c.scenario_index): c for c in clips if c.role == "main"}
    if not built:
        raise ServiceError("conflict", f"study {study.slug!r} has no clips yet; the researcher must run `legible clips build`")
    main = [built[key] for key in definition.participant_clips(sequence) if key in built]
    if not main:
        raise ServiceError("conflict", f"study {study.slug!r} has no clips for its current design; the researcher "
                                       "must run `legible clips build`")
    order = [main[i] for i in study_order(len(main), sequence, definition.ordering, definition.seed)]
    attention = next((c for c in clips if c.role == "attention"), None)
    if attention is not None:
        order = insert_attention(order, attention, definition.attention.position if definition.attention else None)
    practice = next((c for c in clips if c.role == "practice"), None)
    return ([practice] if practice is not None else []) + order


def start_session(session: Session, slug: str, participant_id: str | None = None, prolific_pid: str | None = None,
                  prolific_study_id: str | None = None, prolific_session_id: str | None = None,
                  user_agent: str = "") -> Participant:
    """The participant's session: resumed by participant id or Prolific id, else created with
    its presentation order and one row per trial."""
    study = get_study(session, slug)
    if participant_id:
        participant = session.get(Participant, participant_id)
        if participant is not None and participant.study_id == study.id and (
                not prolific_pid or participant.prolific_pid == prolific_pid):
            return participant
    if prolific_pid:
        found = session.exec(select(Participant).where(Participant.study_id == study.id,
                                                       Participant.prolific_pid == prolific_pid)).first()
        if found is not None:
            return found
    sequence = session.exec(select(func.count()).select_from(Participant).where(Participant.study_id == study.id)).one()
    clips = _presentation(session, study, int(sequence))
    participant = Participant(study_id=study.id, sequence=int(sequence), prolific_pid=prolific_pid or None,
                              prolific_study_id=prolific_study_id or None,
                              prolific_session_id=prolific_session_id or None,
                              order_json=json.dumps([c.id for c in clips]), user_agent=user_agent[:512])
    definition = definition_of(study)
    if definition.completion_code:
        participant.completion_code = definition.completion_code
    session.add(participant)
    for position, clip in enumerate(clips):
        session.add(Trial(participant_id=participant.id, position=position, role=clip.role, clip_id=clip.id))
    try:
        session.commit()
    except IntegrityError:
        # The same Prolific participant opened the study twice at once: the other request won.
        session.rollback()
        found = session.exec(select(Participant).where(Participant.study_id == study.id,
                                                       Participant.prolific_pid == prolific_pid)).first()
        if found is None:
            raise
        return found
    session.refresh(participant)
    return participant


def state(session: Session, participant: Participant) -> dict[str, Any]:
    study = session.get(Study, participant.study_id)
    definition = definition_of(study)
    trials = _trials(session, participant)
    answered = sum(t.answered_at is not None for t in trials)
    if participant.completed_at is not None:
        stage = "done"
    elif participant.consented_at is None:
        stage = "consent"
    elif answered < len(trials):
        stage = "trials"
    elif definition.questionnaire and participant.questionnaire_json is None:
        stage = "questionnaire"
    else:
        stage = "complete"
    out = {"participant_id": participant.id, "study": study.slug, "stage": stage, "answered": answered,
           "total": len(trials)}
    if stage == "done":
        out.update(_completion(definition, participant))
    return out


def consent(session: Session, participant: Participant) -> None:
    if participant.consented_at is None:
        participant.consented_at = utcnow()
        session.add(participant)
        session.commit()


def _public_trial(trial: Trial, clip: Clip, total: int) -> dict[str, Any]:
    # Only what the page needs to play and ask: an opaque id, the video URL (by opaque clip
    # id), the two colours in a fixed order. Nothing about planner, viewpoint or goal.
    return {"trial_id": trial.id, "position": trial.position + 1, "total": total,
            "practice": trial.role == "practice", "video_url": f"/api/clips/{clip.id}",
            "media_type": clip.media_type, "choices": clip.choices}


def current_trial(session: Session, participant: Participant) -> dict[str, Any]:
    if participant.consented_at is None:
        raise ServiceError("conflict", "consent first (POST .../consent)")
    trials = _trials(session, participant)
    for trial in trials:
        if trial.answered_at is None:
            if trial.served_at is None:
                trial.served_at = utcnow()
                session.add(trial)
                session.commit()
                session.refresh(trial)
            return _public_trial(trial, session.get(Clip, trial.clip_id), len(trials))
    raise ServiceError("conflict", "every trial is answered; go on to the questionnaire or completion")


def answer(session: Session, participant: Participant, trial_id: str, paused: bool, t_pause: float | None,
           guess: str, reaction_time_ms: float | None) -> dict[str, Any]:
    """Lock the answer of one trial and score it. A repeated identical submission returns the
    same result; a different answer to an answered trial is refused (conflict)."""
    if participant.consented_at is None:
        raise ServiceError("conflict", "consent first (POST .../consent)")
    if participant.completed_at is not None:
        raise ServiceError("conflict", "this session is complete; answers can no longer change")
    trial = session.get(Trial, trial_id)
    if trial is None or trial.participant_id != participant.id:
        raise ServiceError("not_found", "unknown trial id for this participant")
    clip = session.get(Clip, trial.clip_id)
    if guess not in clip.choices:
        raise ServiceError("invalid", f"guess must be one of the clip's objects: {', '.join(clip.choices)}; got {guess!r}")
    try:
        stored_pause = scoring.validate_pause(t_pause, paused, clip.duration)
    except scoring.PauseTimeError as err:
        raise ServiceError("invalid", str(err)) from None
    if reaction_time_ms is not None and not (0 <= reaction_time_ms < 3.6e6):
        raise ServiceError("invalid", "reaction_time_ms must lie in [0, 3600000)")
    if trial.answered_at is not None:
        return _repeat(trial, paused, stored_pause, guess)
    earlier = session.exec(select(func.count()).select_from(Trial).where(
        Trial.participant_id == participant.id, Trial.position < trial.position,
        Trial.answered_at.is_(None))).one()
    if earlier:
        raise ServiceError("conflict", "answer the earlier trials first, in order")
    correct = guess == clip.goal_color
    value = scoring.score(stored_pause, clip.duration, correct)
    result = session.exec(update(Trial).where(Trial.id == trial.id, Trial.answered_at.is_(None)).values(
        answered_at=utcnow(), paused=paused, t_pause=stored_pause, t_pause_reported=t_pause,
        t_video=clip.duration, guess=guess, correct=correct, score=value, reaction_time_ms=reaction_time_ms,
        served_at=trial.served_at or utcnow()))
    session.commit()
    if result.rowcount == 0:  # another request answered it in between
        session.refresh(trial)
        return _repeat(trial, paused, stored_pause, guess)
    return {"trial_id": trial.id, "locked": True, "repeated": False}


def _repeat(trial: Trial, paused: bool, t_pause: float, guess: str) -> dict[str, Any]:
    same = trial.paused == paused and trial.guess == guess and abs((trial.t_pause or 0) - t_pause) < 1e-9
    if not same:
        raise ServiceError("conflict", "this trial is already answered with a different answer; answers cannot change")
    return {"trial_id": trial.id, "locked": True, "repeated": True}


def submit_questionnaire(session: Session, participant: Participant, answers: dict[str, str]) -> None:
    study = session.get(Study, participant.study_id)
    definition = definition_of(study)
    questions = {q.id: q for q in definition.questionnaire}
    if not questions:
        raise ServiceError("conflict", "this study has no questionnaire")
    for key, value in answers.items():
        if key not in questions:
            raise ServiceError("invalid", f"unknown question {key!r}; questions are {', '.join(questions)}")
        if value not in questions[key].options:
            raise ServiceError("invalid", f"answer to {key!r} must be one of: {', '.join(questions[key].options)}")
    for q in questions.values():
        if q.required and q.id not in answers:
            raise ServiceError("invalid", f"question {q.id!r} is required")
    text = json.dumps(answers, sort_keys=True)
    if participant.questionnaire_json is not None:
        if participant.questionnaire_json != text:
            raise ServiceError("conflict", "the questionnaire is already answered differently")
        return
    participant.questionnaire_json = text
    session.add(participant)
    session.commit()


def _completion(definition: StudyDefinition, participant: Participant) -> dict[str, Any]:
    url = definition.completion_url.replace("{code}", participant.completion_code) if definition.completion_url else None
    return {"completion_code": participant.completion_code, "redirect_url": url, "end_text": definition.end_text}


def complete(session: Session, participant: Participant) -> dict[str, Any]:
    """Mark the session complete once every trial is stored; returns the completion code and
    the redirect URL. Called again, it returns the same."""
    current = state(session, participant)
    if current["stage"] == "done":
        return current
    if current["stage"] != "complete":
        raise ServiceError("conflict", f"the session is not finished yet (stage: {current['stage']})")
    participant.completed_at = utcnow()
    session.add(participant)
    session.commit()
    return state(session, participant)
