"""Request and response bodies of the study API (pydantic). Unknown fields are refused and
floats must be finite, so malformed input is a 422 that says which field is wrong."""

from __future__ import annotations

from typing import Optional

from pydantic import BaseModel, ConfigDict, Field

ID = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SessionRequest(Strict):
    participant_id: Optional[str] = Field(default=None, max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")
    PROLIFIC_PID: Optional[str] = Field(default=None, max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")
    STUDY_ID: Optional[str] = Field(default=None, max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")
    SESSION_ID: Optional[str] = Field(default=None, max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")


class AnswerRequest(Strict):
    paused: bool
    t_pause: Optional[float] = Field(default=None, allow_inf_nan=False,
                                     description="media time (s) of the video at the pause")
    guess: str = Field(min_length=1, max_length=16)
    reaction_time_ms: Optional[float] = Field(default=None, allow_inf_nan=False,
                                              description="wall-clock ms from playback start to the pause")


class QuestionnaireRequest(Strict):
    answers: dict[str, str] = Field(default_factory=dict, max_length=32)


class StudyInfo(BaseModel):
    slug: str
    title: str
    consent: str
    instructions: str
    end_text: str
    questionnaire: list[dict]


class SessionState(BaseModel):
    participant_id: str
    study: str
    stage: str
    answered: int
    total: int
    completion_code: Optional[str] = None
    redirect_url: Optional[str] = None
    end_text: Optional[str] = None


class TrialInfo(BaseModel):
    trial_id: str
    position: int
    total: int
    practice: bool
    video_url: str
    media_type: str
    choices: list[str]


class AnswerResult(BaseModel):
    trial_id: str
    locked: bool
    repeated: bool
