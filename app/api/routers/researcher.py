"""Researcher endpoints: every one needs the token."""

from __future__ import annotations

import json
from typing import Annotated, Any

from fastapi import APIRouter, Path, Query
from fastapi.responses import JSONResponse, Response

from app.api.deps import DB, Researcher, releases_db
from app.api.schemas import error_responses
from study import export, service, trials
from study.models import Clip, Trial
from study.results import POPULATIONS, results

router = APIRouter(prefix="/api/researcher", tags=["researcher"], dependencies=[Researcher],
                   responses=error_responses(401, 403, 404, 413, 422))
CSV_RESPONSE: dict[int | str, dict[str, Any]] = {200: {"content": {"text/csv": {"schema": {"type": "string"}}},
                      "description": "one row per trial (spreadsheet-safe)"}}
Slug = Annotated[str, Path(max_length=64, pattern=r"^[a-z0-9][a-z0-9_-]*$")]
OpaqueId = Annotated[str, Path(max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")]
Population = Annotated[str | None, Query(pattern="^(" + "|".join(POPULATIONS) + ")$",
                                         description="whose trials the aggregates count: human (people only), "
                                                     "simulated (model participants only) or all; default: the "
                                                     "study file's ([study] include_simulated: all, else human)")]


@router.get("/studies")
@releases_db
def studies(db: DB):
    out = []
    for study in service.list_studies(db):
        progress = results(db, study)["progress"]
        out.append({"slug": study.slug, "title": study.title, **progress})
    return out


@router.get("/studies/{slug}/results")
@releases_db
def study_results(slug: Slug, db: DB, participants: Population = None):
    return results(db, service.get_study(db, slug), population=participants)


@router.get("/studies/{slug}/clips")
@releases_db
def study_clips(slug: Slug, db: DB):
    study = service.get_study(db, slug)
    return [{"clip_id": c.id, "role": c.role, "planner": c.planner, "viewpoint": c.viewpoint,
             "scenario": c.scenario_name, "scenario_index": c.scenario_index, "take": c.repetition,
             "scenario_detail": json.loads(c.scenario_json), "goal_color": c.goal_color,
             "distraction_color": c.distraction_color, "color_assignment": c.color_assignment,
             "motion_id": c.motion_id, "timing": c.timing, "duration": c.duration, "fps": c.fps, "frames": c.frames,
             "planner_success": c.planner_success}
            for c in service.active_clips(db, study)]


@router.get("/studies/{slug}/export.csv", response_class=Response, responses=CSV_RESPONSE)
@releases_db
def export_csv(slug: Slug, db: DB):
    study = service.get_study(db, slug)
    body = export.to_csv(export.trial_rows(db, study))
    return Response(body, media_type="text/csv; charset=utf-8",
                    headers={"Content-Disposition": f'attachment; filename="{study.slug}-trials.csv"'})


@router.get("/studies/{slug}/export.json")
@releases_db
def export_json(slug: Slug, db: DB):
    study = service.get_study(db, slug)
    return JSONResponse(export.to_json(db, study),
                        headers={"Content-Disposition": f'attachment; filename="{study.slug}.json"'})


@router.get("/sessions/{participant_id}/trials/{trial_id}/stimulus")
@releases_db
def trial_stimulus(participant_id: OpaqueId, trial_id: OpaqueId, db: DB):
    """Which clip a participant's trial shows, and the colours this participant sees its goal and
    distraction in: what a model participant (``legible study simulate``) needs to watch the
    clip's motion. The truth stays behind the token; the participant API never says it."""
    trial = db.get(Trial, trial_id)
    participant = service.get_participant(db, participant_id)
    if trial is None or trial.participant_id != participant.id:
        raise service.ServiceError("not_found", "unknown trial id for this participant")
    clip = db.get(Clip, trial.clip_id)
    if clip is None:  # a trial's clip row is never deleted; a hand-edited database could lose it
        raise service.ServiceError("not_found", "this trial's clip is no longer in the catalogue")
    shown = trials.clip_file(clip)
    return {"participant_id": participant.id, "trial_id": trial.id, "clip_id": clip.id, "role": trial.role,
            "goal_color": shown.goal_color, "distraction_color": shown.distraction_color,
            "duration": clip.duration, "fps": clip.fps}
