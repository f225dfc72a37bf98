"""The participant flow and the researcher's views, as plain functions over a database session
(no web framework here; ``app/api`` maps ``ServiceError.kind`` to HTTP status codes).

Stages of a participant: consent -> trials (practice first) -> questionnaire (if the study has
one) -> complete (waiting for the final commit) -> done. One trial's requests (play, pause,
answer) are in ``study.trials``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

from sqlalchemy import Connection, bindparam, func, insert, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm.attributes import set_committed_value
from sqlmodel import Session, col

from study.catalogue import clips_in_assignment
from study.db import one_writer
from study.definition import StudyDefinition, study_from_dict
from study.design import insert_attention, study_order
from study.models import CLIP, PARTICIPANT, STUDY, TRIAL, Clip, Participant, Study, opaque_id, utcnow


class ServiceError(Exception):
    """A refused request. ``kind``: not_found, conflict, invalid, forbidden or rate_limited."""

    def __init__(self, kind: str, message: str, retry_after: int | None = None):
        super().__init__(message)
        self.kind, self.message, self.retry_after = kind, message, retry_after


@lru_cache(maxsize=64)
def _definition(text: str) -> StudyDefinition:
    return study_from_dict(json.loads(text))


def definition_of(study: Study) -> StudyDefinition:
    return _definition(study.definition_json)


def get_study(session: Session, slug: str) -> Study:
    study = session.scalars(select(Study).where(col(Study.slug) == slug)).first()
    if study is None:
        raise ServiceError("not_found", f"no study called {slug!r}")
    return study


def study_id(study: Study) -> int:
    """A stored study's id (a Study that was never stored has none)."""
    if study.id is None:
        raise ValueError(f"study {study.slug!r} is not stored yet")
    return study.id


def study_of(session: Session, participant: Participant) -> Study:
    study = session.get(Study, participant.study_id)
    if study is None:  # the foreign key makes this impossible; a clear message if it happens anyway
        raise ServiceError("not_found", "this participant's study no longer exists")
    return study


def list_studies(session: Session) -> list[Study]:
    return list(session.scalars(select(Study).order_by(col(Study.id))))


def active_clips(session: Session, study: Study) -> list[Clip]:
    return list(session.scalars(select(Clip).where(col(Clip.study_id) == study.id, col(Clip.active).is_(True))))


_ACTIVE_CLIP_IDS = (select(CLIP.c.id).where(CLIP.c.study_id == bindparam("sid"), CLIP.c.active.is_(True))
                    .order_by(CLIP.c.id))


@dataclass
class _Presentable:
    ids: tuple[str, ...]  # the study's active clip ids, sorted
    clips: list[Clip]  # those clips, detached from any session: read them, never change them
    totals: dict[str, int] = field(default_factory=dict)  # definition text -> trials per participant


_PRESENTABLE: dict[int, _Presentable] = {}


def _presentable(session: Session, study: Study) -> _Presentable:
    """A clip row never changes once built; only which rows are active does (``legible clips
    build``). So each process keeps a study's active clips under the tuple of their ids, and a
    call reads just those ids - not every clip as an ORM object at each new session and consent."""
    ids = tuple(session.scalars(_ACTIVE_CLIP_IDS, {"sid": study_id(study)}))
    cached = _PRESENTABLE.get(study_id(study))
    if cached is None or cached.ids != ids:
        # A session of its own, closed at once: its objects keep their values, detached.
        with Session(session.get_bind(), expire_on_commit=False) as loader:
            clips = list(loader.scalars(select(Clip).where(col(Clip.id).in_(ids)).order_by(col(Clip.id))))
        cached = _PRESENTABLE[study_id(study)] = _Presentable(ids, clips)
    return cached


def presentable_clips(session: Session, study: Study) -> list[Clip]:
    """The study's active clips, for ``presentation`` (which only reads them)."""
    return _presentable(session, study).clips


def trials_before_consent(session: Session, study: Study) -> int:
    """How many trials a participant will have (their trials are made at consent)."""
    cached = _presentable(session, study)
    total = cached.totals.get(study.definition_json)
    if total is None:
        total = cached.totals[study.definition_json] = len(presentation(
            definition_of(study), clips_in_assignment(cached.clips, 0), 0, study.slug))
    return total


def get_participant(session: Session, participant_id: str, study: Study | None = None) -> Participant:
    participant = session.get(Participant, participant_id)
    if participant is None or (study is not None and participant.study_id != study.id):
        raise ServiceError("not_found", "unknown participant id (start again from the study link)")
    return participant


# ---------------------------------------------------------------------- sessions
def presentation(definition: StudyDefinition, clips: list[Clip], sequence: int, slug: str = "") -> list[Clip]:
    """The clips participant number ``sequence`` sees, in order: the practice clip, then this
    participant's study clips (each condition on the scenario variant the counterbalancing
    gives it, ``StudyDefinition.participant_clips``) in the order of ``study_order``, with the
    attention check among them. Conditions whose clips are not built are left out."""
    built = {(c.planner, c.viewpoint, c.repetition, c.scenario_index): c for c in clips if c.role == "main"}
    if not built:
        raise ServiceError("conflict", f"study {slug!r} has no clips yet; the researcher must run `legible clips build`")
    main = [built[key] for key in definition.participant_clips(sequence) if key in built]
    if not main:
        raise ServiceError("conflict", f"study {slug!r} has no clips for its current design; the researcher "
                                       "must run `legible clips build`")
    order = [main[i] for i in study_order(len(main), sequence, definition.ordering, definition.seed)]
    attention = next((c for c in clips if c.role == "attention"), None)
    if attention is not None:
        order = insert_attention(order, attention, definition.attention.position if definition.attention else None)
    practice = next((c for c in clips if c.role == "practice"), None)
    return ([practice] if practice is not None else []) + order


TAKEN_PART = ("this Prolific ID has already taken part in this study, in another session; if that was you, "
              "go back to the browser and link you started from (or contact the researcher on Prolific)")


def _resume_prolific(found: Participant, participant_id: str | None, prolific_session_id: str | None) -> Participant:
    """A Prolific participant is resumed only from their own session: the same SESSION_ID, or
    the participant id their browser stored. Anyone else posting their PROLIFIC_PID gets 409."""
    if (prolific_session_id and found.prolific_session_id == prolific_session_id) or found.id == participant_id:
        return found
    raise ServiceError("conflict", TAKEN_PART)


def start_session(session: Session, study: Study, participant_id: str | None = None, prolific_pid: str | None = None,
                  prolific_study_id: str | None = None, prolific_session_id: str | None = None,
                  user_agent: str = "", before_create: Callable[[], None] | None = None,
                  simulated: bool = False) -> Participant:
    """The participant's session: resumed by participant id (or a Prolific participant's own
    session), else created. ``before_create`` runs only when a new participant is about to be
    created (the rate limit). The presentation order and the trials come at consent.
    ``simulated`` marks a new participant as a model participant (the caller checks the token)."""
    if participant_id:
        participant = session.get(Participant, participant_id)
        if participant is not None and participant.study_id == study.id and (
                not prolific_pid or participant.prolific_pid == prolific_pid):
            return participant
    if prolific_pid:
        found = _prolific_participant(session, study, prolific_pid)
        if found is not None:
            return _resume_prolific(found, participant_id, prolific_session_id)
    if before_create is not None:
        before_create()
    participant = Participant(study_id=study_id(study), prolific_pid=prolific_pid or None,
                              prolific_study_id=prolific_study_id or None,
                              prolific_session_id=prolific_session_id or None, user_agent=user_agent[:512],
                              simulated=simulated)
    definition = definition_of(study)
    if definition.completion_code:
        participant.completion_code = definition.completion_code
    try:
        # One INSERT of the new row's values (the object stays outside the session: nothing of
        # it is ever flushed again); the unit of work would cost more than the request's SQL.
        conn = session.connection()
        with one_writer(conn):
            conn.execute(_NEW_PARTICIPANT, participant.model_dump())
            session.commit()
    except IntegrityError:
        # The same Prolific participant opened the study twice at once: the other request won.
        session.rollback()
        found = _prolific_participant(session, study, prolific_pid) if prolific_pid else None
        if found is None:
            raise
        return _resume_prolific(found, participant_id, prolific_session_id)
    return participant


def _prolific_participant(session: Session, study: Study, prolific_pid: str) -> Participant | None:
    return session.scalars(select(Participant).where(col(Participant.study_id) == study.id,
                                                     col(Participant.prolific_pid) == prolific_pid)).first()


_NEW_PARTICIPANT = insert(PARTICIPANT)
_COUNTS = select(func.count(TRIAL.c.id), func.count(TRIAL.c.answered_at)).where(
    TRIAL.c.participant_id == bindparam("pid"))


def _counts(session: Session, participant: Participant) -> tuple[int, int]:
    """(trials, answered trials) of a participant, in one query."""
    total, answered = session.execute(_COUNTS, {"pid": participant.id}).one()
    return int(total), int(answered)


def state(session: Session, participant: Participant, study: Study | None = None) -> dict[str, Any]:
    """Where the participant stands. ``study``: theirs, if the caller has it at hand (a session
    keeps an object only while something refers to it, so looking it up again may query)."""
    study = study or study_of(session, participant)
    definition = definition_of(study)
    if participant.consented_at is None:
        # No trials yet (they come with the sequence number at consent): say how many there will be.
        total, answered = trials_before_consent(session, study), 0
    else:
        total, answered = _counts(session, participant)
    if participant.completed_at is not None:
        stage = "done"
    elif participant.consented_at is None:
        stage = "consent"
    elif answered < total:
        stage = "trials"
    elif definition.questionnaire and participant.questionnaire_json is None:
        stage = "questionnaire"
    else:
        stage = "complete"
    out = {"participant_id": participant.id, "study": study.slug, "stage": stage, "answered": answered,
           "total": total}
    if stage == "done":
        out.update(_completion(definition, participant))
    return out


_CLAIM_CONSENT = (update(PARTICIPANT).where(PARTICIPANT.c.id == bindparam("pid"), PARTICIPANT.c.consented_at.is_(None))
                  .values(consented_at=bindparam("now", type_=PARTICIPANT.c.consented_at.type)))
_TAKE_NUMBER = (update(STUDY).where(STUDY.c.id == bindparam("sid")).values(next_sequence=STUDY.c.next_sequence + 1)
                .returning(STUDY.c.next_sequence))
_SET_ORDER = (update(PARTICIPANT).where(PARTICIPANT.c.id == bindparam("pid"))
              .values(sequence=bindparam("v_sequence"), order_json=bindparam("v_order"),
                      color_assignment=bindparam("v_assignment")))
_NEW_TRIAL = insert(TRIAL)


def consent(session: Session, participant: Participant, color_bit: int = 0, study: Study | None = None) -> None:
    """Record consent and only now give the participant a sequence number (so abandoned landing
    pages take none), the presentation order it implies, a colour version and the trials - all
    in one transaction. The number comes from the study's counter by ``UPDATE ... RETURNING``:
    concurrent consents queue on the counter's row lock (PostgreSQL) or the write lock (SQLite),
    so numbers are distinct and, as a failed transaction gives its number back, contiguous."""
    if participant.consented_at is not None:
        return
    study = study or study_of(session, participant)
    definition = definition_of(study)
    all_clips = presentable_clips(session, study)
    # Refuse before writing if there is nothing to show.
    presentation(definition, clips_in_assignment(all_clips, 0), 0, study.slug)
    # The reads above hold no lock (READ COMMITTED on PostgreSQL; no transaction is open on
    # SQLite until the first write), so the first UPDATE below is where a consent queues.
    conn = session.connection()
    with one_writer(conn):
        _consent_writes(session, conn, participant, study, definition, all_clips, color_bit)


def _consent_writes(session: Session, conn: Connection, participant: Participant, study: Study,
                    definition: StudyDefinition, all_clips: list[Clip], color_bit: int) -> None:
    now = utcnow()
    if conn.execute(_CLAIM_CONSENT, {"pid": participant.id, "now": now}).rowcount == 0:
        session.rollback()  # a concurrent request consented for this participant
        session.refresh(participant)
        return
    if participant.sequence is not None:  # made by an older version, with its number and trials
        session.commit()
        session.refresh(participant)
        return
    number = conn.execute(_TAKE_NUMBER, {"sid": study_id(study)}).scalar_one() - 1
    # Consecutive participants alternate colour assignments; the secret's bit says who starts.
    assignment = (number % 2) ^ (color_bit & 1)
    order = presentation(definition, clips_in_assignment(all_clips, assignment), number, study.slug)
    order_json = json.dumps([c.id for c in order])
    conn.execute(_SET_ORDER, {"pid": participant.id, "v_sequence": number, "v_order": order_json,
                              "v_assignment": assignment})
    # One multi-row INSERT, not an ORM object per trial.
    conn.execute(_NEW_TRIAL, [{"id": opaque_id(), "participant_id": participant.id, "position": position,
                               "role": clip.role, "clip_id": clip.id, "plays": 0, "implausible_timing": False}
                              for position, clip in enumerate(order)])
    session.commit()
    # What was written, without reading it back (set as the stored state, so nothing is flushed again).
    for name, value in (("consented_at", now), ("sequence", number), ("order_json", order_json),
                        ("color_assignment", assignment)):
        set_committed_value(participant, name, value)


def submit_questionnaire(session: Session, participant: Participant, answers: dict[str, str],
                         study: Study | None = None) -> None:
    definition = definition_of(study or study_of(session, participant))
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
    if participant.questionnaire_json is None:
        conn = session.connection()
        with one_writer(conn):
            stored = conn.execute(_SET_QUESTIONNAIRE, {"pid": participant.id, "v": text}).rowcount
            session.commit()
        if stored:
            set_committed_value(participant, "questionnaire_json", text)
            return
        session.refresh(participant)  # a concurrent request answered it first
    if participant.questionnaire_json != text:
        raise ServiceError("conflict", "the questionnaire is already answered differently")


_SET_QUESTIONNAIRE = (update(PARTICIPANT).where(PARTICIPANT.c.id == bindparam("pid"),
                                                PARTICIPANT.c.questionnaire_json.is_(None))
                      .values(questionnaire_json=bindparam("v")))
_SET_COMPLETED = (update(PARTICIPANT).where(PARTICIPANT.c.id == bindparam("pid"), PARTICIPANT.c.completed_at.is_(None))
                  .values(completed_at=bindparam("now", type_=PARTICIPANT.c.completed_at.type)))


def _completion(definition: StudyDefinition, participant: Participant) -> dict[str, Any]:
    url = definition.completion_url.replace("{code}", participant.completion_code) if definition.completion_url else None
    return {"completion_code": participant.completion_code, "redirect_url": url, "end_text": definition.end_text}


def complete(session: Session, participant: Participant, study: Study | None = None) -> dict[str, Any]:
    """Mark the session complete once every trial is stored; returns the completion code and
    the redirect URL. Called again, it returns the same."""
    study = study or study_of(session, participant)
    current = state(session, participant, study)
    if current["stage"] == "done":
        return current
    if current["stage"] != "complete":
        raise ServiceError("conflict", f"the session is not finished yet (stage: {current['stage']})")
    now, conn = utcnow(), session.connection()
    with one_writer(conn):
        done = conn.execute(_SET_COMPLETED, {"pid": participant.id, "now": now}).rowcount
        session.commit()
    if done:
        set_committed_value(participant, "completed_at", now)
    else:
        session.refresh(participant)  # a concurrent request completed it first
    return {**current, "stage": "done", **_completion(definition_of(study), participant)}
