"""One trial's requests: the current trial (a read: it writes nothing), play (playback starts;
counted, timed on the server), pause (final, recorded before the guess) and answer (locked and
scored). These are the study's hot path (four requests per answer), so each is one read and at
most one write, in SQLAlchemy Core on a plain connection: no ORM objects, no unit of work.

Each write is a single UPDATE whose WHERE clause re-checks everything it depends on (the trial
still open, no earlier trial unanswered), so it is atomic on its own and needs no transaction
around the read before it: the caller may hand an AUTOCOMMIT connection (the API does: one
round trip per statement on PostgreSQL, no BEGIN or COMMIT), and ``conn.commit()`` after each
write keeps a transactional connection correct too.

Timing the server can check: the wall-clock time between the recorded playback start and the
recorded pause can never be shorter than the media time at the pause (less
``PLAUSIBILITY_TOLERANCE_S``), and a pause needs a playback start before it. Answers that break
this are stored, flagged ``implausible_timing`` and (by default) left out of the aggregates: a
script that answers at t = 0 a few milliseconds after fetching the trial is flagged, not
scored 1.0. The page asks the server to record the start *before* it starts the video, so
network delay only ever makes the measured time longer, never shorter.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import Connection, Row, bindparam, exists, func, select, update

from study import scoring
from study.db import one_writer
from study.models import CLIP, PARTICIPANT, TRIAL, Clip, as_utc, choices_of, utcnow
from study.service import ServiceError

# How much shorter (s) than the media time the server's measured time may be: clock
# granularity and the browser's media clock running a little ahead of the wall clock.
PLAUSIBILITY_TOLERANCE_S = 0.25
# A result row of any columns (SQLAlchemy's Row is generic in its column types); a trial's row
# has the columns of _TRIAL_COLUMNS, with its participant's and its clip's where so selected.
AnyRow = Row[*tuple[Any, ...]]
TrialRow = AnyRow


@dataclass(frozen=True)
class ClipFile:
    filename: str
    goal_color: str
    distraction_color: str


def clip_file(clip: Clip) -> ClipFile:
    """The file shown for ``clip`` and its colours. The catalogue renders every motion in both
    colour assignments as clip rows of their own (``Clip.color_assignment``), and consent gives
    a participant the rows of their assignment only (``service.consent``), so a trial's clip
    is the participant's rendering. Everything that needs a shown file or goal colour goes
    through here."""
    return ClipFile(clip.filename, clip.goal_color, clip.distraction_color)


@dataclass(frozen=True)
class ClipFacts:
    """What a trial request needs of its clip, read with the trial in the same query."""

    duration: float
    media_type: str
    choices: tuple[str, ...]
    file: ClipFile


_CLIP_COLUMNS = (CLIP.c.duration, CLIP.c.media_type, CLIP.c.filename, CLIP.c.goal_color, CLIP.c.distraction_color)


def _clip_facts(row: AnyRow) -> ClipFacts:
    return ClipFacts(float(row.duration), row.media_type, tuple(choices_of(row.goal_color, row.distraction_color)),
                     ClipFile(row.filename, row.goal_color, row.distraction_color))


# Every statement is built once, here, with bound parameters: SQLAlchemy compiles each once
# per process and caches it.
_TRIAL_COLUMNS = (TRIAL.c.id, TRIAL.c.participant_id, TRIAL.c.position, TRIAL.c.clip_id, TRIAL.c.paused,
                  TRIAL.c.t_pause, TRIAL.c.t_pause_reported, TRIAL.c.play_started_at, TRIAL.c.paused_at,
                  TRIAL.c.answered_at, TRIAL.c.implausible_timing, TRIAL.c.guess)
_OPEN = (select(*_TRIAL_COLUMNS, PARTICIPANT.c.consented_at, PARTICIPANT.c.completed_at, *_CLIP_COLUMNS)
         .select_from(TRIAL.join(PARTICIPANT, PARTICIPANT.c.id == TRIAL.c.participant_id)
                      .join(CLIP, CLIP.c.id == TRIAL.c.clip_id))
         .where(TRIAL.c.id == bindparam("tid"), TRIAL.c.participant_id == bindparam("b_pid")))
_RELOAD = select(*_TRIAL_COLUMNS).where(TRIAL.c.id == bindparam("tid"))
_PARTICIPANT_EXISTS = select(PARTICIPANT.c.id).where(PARTICIPANT.c.id == bindparam("pid"))
# The participant and all their trials with their clips, in order, in one query (no trials
# before consent).
_SESSION_TRIALS = (select(PARTICIPANT.c.consented_at, TRIAL.c.id, TRIAL.c.position, TRIAL.c.role,
                          TRIAL.c.answered_at, TRIAL.c.paused_at, TRIAL.c.t_pause_reported, TRIAL.c.plays,
                          *_CLIP_COLUMNS)
                   .select_from(PARTICIPANT.outerjoin(TRIAL, TRIAL.c.participant_id == PARTICIPANT.c.id)
                                .outerjoin(CLIP, CLIP.c.id == TRIAL.c.clip_id))
                   .where(PARTICIPANT.c.id == bindparam("pid")).order_by(TRIAL.c.position))
_TRIAL_CLIP = (select(*_CLIP_COLUMNS).select_from(TRIAL.join(CLIP, CLIP.c.id == TRIAL.c.clip_id))
               .where(TRIAL.c.id == bindparam("tid"), TRIAL.c.participant_id == bindparam("pid")))
_CLIP_BY_ID = select(*_CLIP_COLUMNS).where(CLIP.c.id == bindparam("cid"))

_EARLIER = TRIAL.alias("earlier")
_TIME = TRIAL.c.paused_at.type
# No earlier trial of the participant is unanswered: checked inside each UPDATE, so keeping
# the order costs no query of its own.
_FIRST_OPEN = ~exists().where(_EARLIER.c.participant_id == bindparam("b_pid"),
                              _EARLIER.c.position < bindparam("b_position"), _EARLIER.c.answered_at.is_(None))
_STILL_OPEN = (TRIAL.c.id == bindparam("tid"), TRIAL.c.paused_at.is_(None), TRIAL.c.answered_at.is_(None),
               _FIRST_OPEN)
# Play reads nothing first: everything ``_open`` would check is in its WHERE clause, correlated
# with the row it updates, and only a refused play reads the trial to say why.
_PLAY = (update(TRIAL).where(
    TRIAL.c.id == bindparam("tid"), TRIAL.c.participant_id == bindparam("pid"), TRIAL.c.paused_at.is_(None),
    TRIAL.c.answered_at.is_(None),
    ~exists().where(_EARLIER.c.participant_id == TRIAL.c.participant_id, _EARLIER.c.position < TRIAL.c.position,
                    _EARLIER.c.answered_at.is_(None)),
    exists().where(PARTICIPANT.c.id == TRIAL.c.participant_id, PARTICIPANT.c.consented_at.is_not(None),
                   PARTICIPANT.c.completed_at.is_(None)))
         .values(plays=TRIAL.c.plays + 1, play_started_at=bindparam("now", type_=_TIME),
                 served_at=func.coalesce(TRIAL.c.served_at, bindparam("now", type_=_TIME)))
         .returning(TRIAL.c.plays))
_PAUSE = (update(TRIAL).where(*_STILL_OPEN)
          .values(paused=True, t_pause=bindparam("v_t_pause"), t_pause_reported=bindparam("v_reported"),
                  paused_at=bindparam("now", type_=_TIME), implausible_timing=bindparam("v_flagged")))
_ANSWER = (update(TRIAL).where(TRIAL.c.id == bindparam("tid"), TRIAL.c.answered_at.is_(None), _FIRST_OPEN)
           .values(answered_at=bindparam("now", type_=_TIME), paused=bindparam("v_paused"),
                   t_pause=bindparam("v_t_pause"), t_pause_reported=bindparam("v_reported"),
                   paused_at=bindparam("v_paused_at", type_=_TIME), implausible_timing=bindparam("v_flagged"),
                   t_video=bindparam("v_t_video"), guess=bindparam("v_guess"), correct=bindparam("v_correct"),
                   score=bindparam("v_score"), reaction_time_ms=bindparam("v_reaction")))
_EARLIER_OPEN = select(func.count()).select_from(TRIAL).where(
    TRIAL.c.participant_id == bindparam("pid"), TRIAL.c.position < bindparam("position"),
    TRIAL.c.answered_at.is_(None))



def _open(conn: Connection, participant_id: str, trial_id: str) -> TrialRow:
    """The trial with its participant's state, in one query; refused before consent and after completion."""
    row = conn.execute(_OPEN, {"tid": trial_id, "b_pid": participant_id}).first()
    if row is None:
        if conn.execute(_PARTICIPANT_EXISTS, {"pid": participant_id}).first() is None:
            raise ServiceError("not_found", "unknown participant id (start again from the study link)")
        raise ServiceError("not_found", "unknown trial id for this participant")
    if row.consented_at is None:
        raise ServiceError("conflict", "consent first (POST .../consent)")
    if row.completed_at is not None:
        raise ServiceError("conflict", "this session is complete; answers can no longer change")
    return row


def _reload(conn: Connection, trial_id: str) -> TrialRow:
    return conn.execute(_RELOAD, {"tid": trial_id}).one()


def _out_of_order(conn: Connection, trial: TrialRow) -> ServiceError:
    if conn.execute(_EARLIER_OPEN, {"pid": trial.participant_id, "position": trial.position}).scalar_one():
        return ServiceError("conflict", "answer the earlier trials first, in order")
    return ServiceError("conflict", "this trial changed meanwhile (another request); reload the page")


def implausible(play_started_at: datetime | None, at: datetime, t_media: float) -> bool:
    """True when no playback start was recorded before ``at``, or less wall-clock time passed
    since it than the media time ``t_media`` (less the tolerance)."""
    if play_started_at is None:
        return True
    elapsed = (at - as_utc(play_started_at)).total_seconds()
    return elapsed < 0 or elapsed < t_media - PLAUSIBILITY_TOLERANCE_S


def current_trial(conn: Connection, participant_id: str) -> dict[str, Any]:
    """The first unanswered trial, as the page needs it: where it stands (``step``: play, or
    answer once a pause is recorded, with the media time of the frozen frame) and how many
    viewings it had. One query; writes nothing."""
    rows = conn.execute(_SESSION_TRIALS, {"pid": participant_id}).all()
    if not rows:
        raise ServiceError("not_found", "unknown participant id (start again from the study link)")
    if rows[0].consented_at is None:
        raise ServiceError("conflict", "consent first (POST .../consent)")
    study_trials = [r for r in rows if r.role != "practice"]
    for row in rows:
        if row.answered_at is None:
            clip = _clip_facts(row)
            # Study trials are numbered 1..N among themselves; the practice clip is not counted.
            number = 0 if row.role == "practice" else 1 + sum(1 for r in study_trials if r.position < row.position)
            return {"trial_id": row.id, "position": number, "total": len(study_trials),
                    "practice": row.role == "practice",
                    "video_url": f"/api/sessions/{participant_id}/trials/{row.id}/video",
                    "media_type": clip.media_type, "choices": list(clip.choices),
                    "step": "answer" if row.paused_at is not None else "play",
                    "paused_at": row.t_pause_reported if row.paused_at is not None else None, "plays": row.plays}
    raise ServiceError("conflict", "every trial is answered; go on to the questionnaire or completion")


def trial_video(conn: Connection, participant_id: str, trial_id: str) -> ClipFacts:
    """The clip of a participant's trial (consent gave them the rows of their colour assignment)."""
    row = conn.execute(_TRIAL_CLIP, {"tid": trial_id, "pid": participant_id}).first()
    if row is None:
        raise ServiceError("not_found", "unknown trial id for this participant")
    return _clip_facts(row)


def clip_by_id(conn: Connection, clip_id: str) -> ClipFacts:
    row = conn.execute(_CLIP_BY_ID, {"cid": clip_id}).first()
    if row is None:
        raise ServiceError("not_found", "unknown clip id")
    return _clip_facts(row)


def play(conn: Connection, participant_id: str, trial_id: str) -> dict[str, Any]:
    """Record that playback starts now (the page waits for this before it plays). Each call is
    one more viewing: a reload during playback makes it two. Refused after the pause."""
    with one_writer(conn):
        plays = conn.execute(_PLAY, {"tid": trial_id, "pid": participant_id, "now": utcnow()}).scalar_one_or_none()
        conn.commit()
    if plays is not None:
        return {"trial_id": trial_id, "plays": plays}
    trial = _open(conn, participant_id, trial_id)  # refused: say why
    if trial.answered_at is not None or trial.paused_at is not None:
        raise ServiceError("conflict", "this trial's video was already paused; the pause is final")
    raise _out_of_order(conn, trial)


def pause(conn: Connection, participant_id: str, trial_id: str, t_pause: float) -> dict[str, Any]:
    """Record the pause at media time ``t_pause``: final (the same pause again is accepted,
    another one refused), and stored before the participant names the object."""
    trial = _open(conn, participant_id, trial_id)
    clip = _clip_facts(trial)
    try:
        stored = scoring.validate_pause(t_pause, True, clip.duration)
    except scoring.PauseTimeError as err:
        raise ServiceError("invalid", str(err)) from None
    if trial.paused_at is not None or trial.answered_at is not None:
        return _same_pause(trial, t_pause)
    with one_writer(conn):
        now = utcnow()
        done = conn.execute(_PAUSE, {"tid": trial_id, "b_pid": trial.participant_id, "b_position": trial.position,
                                     "now": now, "v_t_pause": stored, "v_reported": t_pause,
                                     "v_flagged": implausible(trial.play_started_at, now, stored)})
        conn.commit()
    if done.rowcount == 0:  # a concurrent request recorded a pause first, or the order is wrong
        trial = _reload(conn, trial_id)
        if trial.paused_at is None and trial.answered_at is None:
            raise _out_of_order(conn, trial)
        return _same_pause(trial, t_pause)
    return {"trial_id": trial_id, "t_pause": t_pause, "repeated": False}


def _same_pause(trial: TrialRow, t_pause: float) -> dict[str, Any]:
    if trial.paused is not True or abs((trial.t_pause_reported or 0.0) - t_pause) > 1e-6:
        raise ServiceError("conflict", f"this trial's pause is already recorded at {trial.t_pause_reported} s "
                                       "(or it was watched to the end); the pause is final")
    return {"trial_id": trial.id, "t_pause": t_pause, "repeated": True}


def answer(conn: Connection, participant_id: str, trial_id: str, paused: bool, t_pause: float | None,
           guess: str, reaction_time_ms: float | None) -> dict[str, Any]:
    """Lock the answer of one trial and score it, in one UPDATE. With a recorded pause the
    answer must agree with it; without one, a pause is taken as recorded now (and is
    implausible unless playback started long enough before). A repeated identical submission
    returns the same result; a different answer to an answered trial is refused (conflict)."""
    trial = _open(conn, participant_id, trial_id)
    clip = _clip_facts(trial)
    if guess not in clip.choices:
        raise ServiceError("invalid", f"guess must be one of the clip's objects: {', '.join(clip.choices)}; got {guess!r}")
    if reaction_time_ms is not None and not (0 <= reaction_time_ms < 3.6e6):
        raise ServiceError("invalid", "reaction_time_ms must lie in [0, 3600000)")
    if paused and t_pause is None and trial.paused:
        t_pause = trial.t_pause_reported  # the page may leave out the pause it already recorded
    if trial.answered_at is not None:
        return _repeat(trial, paused, _stored_pause(t_pause, paused, clip.duration), guess)
    paused_at: datetime | None
    if trial.paused_at is not None:
        recorded = float(trial.t_pause_reported or 0.0)
        if not paused or t_pause is None or abs(t_pause - recorded) > 1e-6:
            raise ServiceError("conflict", f"this trial's pause is recorded at {trial.t_pause_reported} s; "
                                           "the pause is final and the answer must say so")
        stored_pause, flagged, paused_at = float(trial.t_pause), bool(trial.implausible_timing), trial.paused_at
    else:
        stored_pause = _stored_pause(t_pause, paused, clip.duration)
        now = utcnow()
        # Not paused: the clip was watched to its end, t_video after the playback start.
        flagged = implausible(trial.play_started_at, now, stored_pause)
        paused_at = now if paused else None
    correct = guess == clip.file.goal_color
    values = {"tid": trial_id, "b_pid": trial.participant_id, "b_position": trial.position, "v_paused": paused,
              "v_t_pause": stored_pause, "v_reported": trial.t_pause_reported if trial.paused_at is not None else t_pause,
              "v_paused_at": paused_at, "v_flagged": flagged, "v_t_video": clip.duration, "v_guess": guess,
              "v_correct": correct, "v_score": scoring.score(stored_pause, clip.duration, correct),
              "v_reaction": reaction_time_ms}
    with one_writer(conn):
        result = conn.execute(_ANSWER, {**values, "now": utcnow()})
        conn.commit()
    if result.rowcount == 0:  # another request answered it in between, or the order is wrong
        trial = _reload(conn, trial_id)
        if trial.answered_at is None:
            raise _out_of_order(conn, trial)
        return _repeat(trial, paused, stored_pause, guess)
    return {"trial_id": trial_id, "locked": True, "repeated": False}


def _stored_pause(t_pause: float | None, paused: bool, duration: float) -> float:
    try:
        return scoring.validate_pause(t_pause, paused, duration)
    except scoring.PauseTimeError as err:
        raise ServiceError("invalid", str(err)) from None


def _repeat(trial: TrialRow, paused: bool, t_pause: float, guess: str) -> dict[str, Any]:
    same = trial.paused == paused and trial.guess == guess and abs((trial.t_pause or 0) - t_pause) < 1e-9
    if not same:
        raise ServiceError("conflict", "this trial is already answered with a different answer; answers cannot change")
    return {"trial_id": trial.id, "locked": True, "repeated": True}
