"""The study's tables (SQLModel). Several studies share one database.

The truth about a clip (planner, viewpoint, scenario, which colour is the goal) lives only
here; participants see a clip through its opaque random id.
"""

from __future__ import annotations

import secrets
from datetime import UTC, datetime

from sqlalchemy import Column, Table, Text, UniqueConstraint
from sqlmodel import Field, SQLModel


def utcnow() -> datetime:
    return datetime.now(UTC)


# Words a random id must not spell by chance, lest a participant read a condition into it.
REVEALING_WORDS = ("expert", "bc", "sac", "rl", "mix", "straight", "side", "top", "goal", "distract", "planner")


def opaque_id(nbytes: int = 12) -> str:
    """A random URL-safe id that says nothing about what it names. It starts with a letter or
    digit, so a spreadsheet never mistakes it for a formula (and the CSV keeps it verbatim),
    and never contains a condition's name in any letter case."""
    while True:
        value = secrets.token_urlsafe(nbytes)
        lowered = value.lower()
        if value[0].isalnum() and not any(word in lowered for word in REVEALING_WORDS):
            return value


def iso_utc(value: datetime | None) -> str | None:
    """ISO 8601 in UTC (SQLite hands back naive datetimes; they were stored as UTC)."""
    if value is None:
        return None
    if value.tzinfo is None:
        value = value.replace(tzinfo=UTC)
    return value.astimezone(UTC).isoformat()


def as_utc(value: datetime) -> datetime:
    """An aware UTC datetime (SQLite returns stored UTC datetimes naive)."""
    return value.replace(tzinfo=UTC) if value.tzinfo is None else value


class Study(SQLModel, table=True):
    __tablename__ = "study"
    id: int | None = Field(default=None, primary_key=True)
    slug: str = Field(index=True, unique=True, max_length=64)
    title: str = ""
    definition_json: str = Field(sa_column=Column(Text, nullable=False))
    created_at: datetime = Field(default_factory=utcnow)
    # The next participant sequence number, taken atomically at consent (UPDATE ... RETURNING):
    # a row lock on PostgreSQL, the database's write lock on SQLite.
    next_sequence: int = Field(default=0, sa_column_kwargs={"server_default": "0"})


class Clip(SQLModel, table=True):
    __tablename__ = "clip"
    id: str = Field(default_factory=opaque_id, primary_key=True, max_length=32)
    study_id: int = Field(foreign_key="study.id", index=True)
    role: str = Field(max_length=16)  # main, practice, attention
    planner: str = Field(max_length=32)
    viewpoint: str = Field(max_length=64)
    repetition: int = 0  # take: tells apart clips of one condition on one variant (0 unless repetitions > variants)
    scenario_index: int = -1  # which [[design.scenarios]] variant (-1: practice, attention)
    scenario_name: str = ""
    scenario_json: str = Field(sa_column=Column(Text, nullable=False))
    goal_color: str = Field(max_length=16)
    distraction_color: str = Field(max_length=16)
    duration: float
    frames: int
    fps: int
    width: int
    height: int
    filename: str = Field(max_length=64)
    media_type: str = Field(default="video/mp4", max_length=32)
    planner_success: bool = False
    # Each motion is rendered twice, once in each colour assignment (0: the goal wears the colour
    # the deployment's secret picks for it, 1: the colours exchanged); both files share motion_id.
    # (server defaults: an older database gains these columns, study.db._add_missing_columns)
    color_assignment: int = Field(default=0, sa_column_kwargs={"server_default": "0"})
    motion_id: str = Field(default="", max_length=32, index=True, sa_column_kwargs={"server_default": ""})
    # the study's timing law: native or equal
    timing: str = Field(default="native", max_length=16, sa_column_kwargs={"server_default": "native"})
    # the study's options for the planner (StudyDefinition.planner_options), canonical JSON
    planner_options: str = Field(default="", sa_column=Column(Text, nullable=False, server_default=""))
    active: bool = True
    created_at: datetime = Field(default_factory=utcnow)

    @property
    def condition(self) -> str:
        return f"{self.planner}/{self.viewpoint}"

    @property
    def choices(self) -> list[str]:
        return choices_of(self.goal_color, self.distraction_color)


def choices_of(goal_color: str, distraction_color: str) -> list[str]:
    """The object colours a participant chooses from, in a fixed (alphabetical) order."""
    return sorted([goal_color, distraction_color])


class Participant(SQLModel, table=True):
    __tablename__ = "participant"
    __table_args__ = (UniqueConstraint("study_id", "prolific_pid", name="uq_participant_prolific"),
                      UniqueConstraint("study_id", "sequence", name="uq_participant_sequence"))
    id: str = Field(default_factory=lambda: opaque_id(16), primary_key=True, max_length=32)
    study_id: int = Field(foreign_key="study.id", index=True)
    # Order index (Latin-square row, shuffle seed, scenario rotation), allocated at consent;
    # None before (an abandoned landing page takes no number).
    sequence: int | None = None
    # Which of the two colour versions of every clip this participant sees (0 or 1).
    color_assignment: int = Field(default=0, sa_column_kwargs={"server_default": "0"})
    prolific_pid: str | None = Field(default=None, max_length=64)
    prolific_study_id: str | None = Field(default=None, max_length=64)
    prolific_session_id: str | None = Field(default=None, max_length=64)
    order_json: str = Field(default="[]", sa_column=Column(Text, nullable=False))  # clip ids in presentation order
    user_agent: str = Field(default="", max_length=512)
    # A model participant (``legible study simulate``), not a person: set at session creation by a
    # holder of the researcher token only, and left out of the human aggregates.
    simulated: bool = Field(default=False, sa_column_kwargs={"server_default": "0"})
    created_at: datetime = Field(default_factory=utcnow)
    consented_at: datetime | None = None
    questionnaire_json: str | None = Field(default=None, sa_column=Column(Text, nullable=True))
    completed_at: datetime | None = None
    completion_code: str = Field(default_factory=lambda: secrets.token_hex(4).upper(), max_length=64)


class Trial(SQLModel, table=True):
    __tablename__ = "trial"
    __table_args__ = (UniqueConstraint("participant_id", "position", name="uq_trial_position"),)
    id: str = Field(default_factory=opaque_id, primary_key=True, max_length=32)
    participant_id: str = Field(foreign_key="participant.id", index=True, max_length=32)
    position: int
    role: str = Field(max_length=16)
    clip_id: str = Field(foreign_key="clip.id", max_length=32)
    served_at: datetime | None = None  # when playback was first asked for (the trial's first play)
    play_started_at: datetime | None = None  # server time of the latest playback start
    plays: int = Field(default=0, sa_column_kwargs={"server_default": "0"})  # viewings (a reload mid-clip: 2)
    paused_at: datetime | None = None  # server time the pause (or the end of the clip) was recorded
    implausible_timing: bool = Field(default=False, sa_column_kwargs={"server_default": "0"})
    answered_at: datetime | None = None
    paused: bool | None = None
    t_pause: float | None = None
    t_pause_reported: float | None = None
    t_video: float | None = None
    guess: str | None = Field(default=None, max_length=16)
    correct: bool | None = None
    score: float | None = None
    reaction_time_ms: float | None = None


# The tables as SQLAlchemy Core sees them, for queries written on columns (``TRIAL.c.answered_at``)
# rather than on the models' attributes, which type checkers read as plain values.
STUDY: Table = SQLModel.metadata.tables["study"]
CLIP: Table = SQLModel.metadata.tables["clip"]
PARTICIPANT: Table = SQLModel.metadata.tables["participant"]
TRIAL: Table = SQLModel.metadata.tables["trial"]
