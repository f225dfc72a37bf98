"""What the researcher sees: per-condition aggregates (the paper's Fig. 7), the same per
condition and scenario variant, per-participant summaries and progress. Practice trials are never counted; participants who missed the
attention check are left out of the aggregates when the study says so."""

from __future__ import annotations

from typing import Any

from sqlmodel import Session, select

from study.catalogue import PLANNER_HINTS
from study.models import Clip, Participant, Study, Trial
from study.scoring import summarize


def _iso(value):
    from study.export import _iso as iso

    return iso(value)
from study.service import active_clips, definition_of


def _joined(session: Session, study: Study):
    return list(session.exec(
        select(Trial, Clip, Participant).join(Clip, Clip.id == Trial.clip_id)
        .join(Participant, Participant.id == Trial.participant_id)
        .where(Participant.study_id == study.id)
        .order_by(Participant.created_at, Participant.id, Trial.position)))


def results(session: Session, study: Study) -> dict[str, Any]:
    definition = definition_of(study)
    rows = _joined(session, study)
    participants: dict[str, dict[str, Any]] = {}
    for trial, clip, person in rows:
        p = participants.setdefault(person.id, {
            "participant_id": person.id, "prolific_pid": person.prolific_pid, "sequence": person.sequence,
            "created_at": _iso(person.created_at), "consented": person.consented_at is not None,
            "completed": person.completed_at is not None, "answered": 0, "total": 0, "scores": [],
            "attention_passed": None})
        p["total"] += 1
        if trial.answered_at is None:
            continue
        p["answered"] += 1
        if trial.role == "attention":
            p["attention_passed"] = bool(trial.correct)
        elif trial.role == "main":
            p["scores"].append(trial.score)
    excluded = {pid for pid, p in participants.items()
                if definition.exclude_failed_attention and p["attention_passed"] is False}
    # Per condition, and per condition and scenario variant: the counterbalancing shows every
    # condition on every variant equally often across participants, so the variant cells say how
    # much the scene matters. One pass over the answered study trials fills both.
    by_condition: dict[tuple, tuple[list, list]] = {}
    by_variant: dict[tuple, tuple[list, list]] = {}
    for t, c, person in rows:
        if t.role == "main" and t.answered_at is not None and person.id not in excluded:
            for cells, key in ((by_condition, (c.planner, c.viewpoint)),
                               (by_variant, (c.planner, c.viewpoint, c.scenario_index))):
                scores, correct = cells.setdefault(key, ([], []))
                scores.append(t.score)
                correct.append(float(t.correct))

    def cell(cells: dict[tuple, tuple[list, list]], key: tuple) -> dict[str, Any]:
        scores, correct = cells.get(key, ([], []))
        return {**summarize(scores).to_dict(), "accuracy": sum(correct) / len(correct) if correct else None}

    names = [spec.name or f"scenario-{i}" for i, spec in enumerate(definition.scenarios)]
    conditions = [{"planner": planner, "viewpoint": viewpoint, **cell(by_condition, (planner, viewpoint))}
                  for planner in definition.planners for viewpoint in definition.viewpoints]
    condition_variants = [{"planner": planner, "viewpoint": viewpoint, "scenario_index": index, "scenario": name,
                           **cell(by_variant, (planner, viewpoint, index))}
                          for planner in definition.planners for viewpoint in definition.viewpoints
                          for index, name in enumerate(names)]
    people = []
    for pid, p in participants.items():
        scores = p.pop("scores")
        summary = summarize(scores)
        people.append({**p, "mean_score": summary.mean, "excluded": pid in excluded})
    built = {c.planner for c in active_clips(session, study) if c.role == "main"}
    missing = [{"planner": name, "hint": PLANNER_HINTS.get(name, "")} for name in definition.planners if name not in built]
    return {
        "study": study.slug, "title": study.title,
        "planners": list(definition.planners), "viewpoints": list(definition.viewpoints),
        "scenarios": names, "conditions": conditions, "condition_variants": condition_variants,
        "participants": people,
        "progress": {
            "participants": len(people), "consented": sum(p["consented"] for p in people),
            "completed": sum(p["completed"] for p in people),
            "trials_answered": sum(p["answered"] for p in people), "trials_total": sum(p["total"] for p in people),
            "excluded": len(excluded)},
        "missing_planners": missing,
    }
