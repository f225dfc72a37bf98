"""The motion behind a clip, for researchers (token required): what a model participant
(``legible study simulate``) watches. The participant API never reaches it (``study.clip_motions``)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Path, Request
from pydantic import BaseModel, Field

from app.api.deps import DB, Researcher, releases_db
from app.api.schemas import error_responses
from study.clip_motions import load_motion, motion_key, trajectory_to_json
from study.models import Clip

router = APIRouter(prefix="/api/researcher", tags=["researcher"], dependencies=[Researcher],
                   responses=error_responses(401, 403, 404, 413, 422))
OpaqueId = Annotated[str, Path(max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")]


class ClipMotion(BaseModel):
    """The Trajectory contract (``robot.trajectory``) of the motion the clip was rendered from, on
    the study's timing and clip length, as the clip shows it (frame k at k / fps from its start)."""

    clip_id: str
    motion_id: str = Field(description="shared by the two colour renderings of one motion")
    fps: int
    clip_duration: float
    times: list[float]
    joints: list[list[float]]
    tip_positions: list[list[float]]
    tip_orientations: list[list[float]]
    scenario: dict[str, Any]
    planner: str
    success: bool
    duration: float
    metadata: dict[str, Any]


@router.get("/clips/{clip_id}/motion", response_model=ClipMotion)
@releases_db
def clip_motion(clip_id: OpaqueId, db: DB, request: Request):
    clip = db.get(Clip, clip_id)
    if clip is None:
        raise HTTPException(404, "unknown clip id")
    trajectory = load_motion(request.app.state.settings.clips_dir, clip)
    if trajectory is None:
        raise HTTPException(404, "no motion is stored for this clip (it was built before motions were kept with "
                                 "the clips): run `legible clips build --force` to render it with its motion")
    return {"clip_id": clip.id, "motion_id": motion_key(clip), "fps": clip.fps, "clip_duration": clip.duration,
            **trajectory_to_json(trajectory)}
