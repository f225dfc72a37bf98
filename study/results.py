"""What the researcher sees: per-condition aggregates (the paper's Fig. 7), the same per
condition and scenario variant, per-participant summaries, the flagged trials and progress.

Practice trials are never counted. By default the aggregates count only participants who
completed the study (``include_partial``), leave out participants who missed the attention
check (``exclude_failed_attention``), trials whose clip was started more than once
(``exclude_replayed``: a reload during playback) and answers whose timing cannot have happened
(``exclude_implausible_timing``); the flagged trials are listed either way.

Model participants (``Participant.simulated``, ``legible study simulate``) are not mixed into
the people's aggregates unless asked: ``population`` picks whose trials are counted, ``human``,
``simulated`` (the model's predicted Fig. 7) or ``all``; left out, it is the study file's choice
(``[study] include_simulated``: ``all`` when true, else ``human``, the default). The progress
says how many of each."""

from __future__ import annotations

from typing import Any

from sqlmodel import Session, col, select

from study.definition import StudyDefinition
from study.models import Clip, Participant, Study, Trial, iso_utc
from study.planner_loading import planner_hint
from study.scoring import CI_METHOD, summarize
from study.service import active_clips, definition_of

POPULATIONS = ("human", "simulated", "all")


def in_population(person: Participant, population: str) -> bool:
    return population == "all" or bool(person.simulated) == (population == "simulated")


def joined_trials(session: Session, study: Study) -> list[tuple[Trial, Clip, Participant]]:
    """Every trial of the study with its clip and participant, in participant and trial order."""
    return list(session.exec(
        select(Trial, Clip, Participant).join(Clip, col(Clip.id) == col(Trial.clip_id))
        .join(Participant, col(Participant.id) == col(Trial.participant_id))
        .where(Participant.study_id == study.id)
        .order_by(col(Participant.created_at), col(Participant.id), col(Trial.position))))


def trial_exclusion(definition: StudyDefinition, trial: Trial) -> str | None:
    """Why an answered trial is left out of the aggregates (None: it counts)."""
    if definition.exclude_implausible_timing and trial.implausible_timing:
        return "implausible timing"
    if definition.exclude_replayed and (trial.plays or 0) > 1:
        return "video started more than once"
    return None


def default_population(definition: StudyDefinition) -> str:
    """Whose trials the aggregates count when a request does not say: the study file's choice."""
    return "all" if definition.include_simulated else "human"


def results(session: Session, study: Study, population: str | None = None) -> dict[str, Any]:
    definition = definition_of(study)
    population = default_population(definition) if population is None else population
    if population not in POPULATIONS:
        raise ValueError(f"population must be one of {', '.join(POPULATIONS)}, got {population!r}")
    every_row = joined_trials(session, study)
    simulated_ids = {person.id for _, _, person in every_row if person.simulated}
    human_ids = {person.id for _, _, person in every_row if not person.simulated}
    rows = [row for row in every_row if in_population(row[2], population)]
    participants: dict[str, dict[str, Any]] = {}
    flagged = []
    for trial, _clip, person in rows:
        p = participants.setdefault(person.id, {
            "participant_id": person.id, "prolific_pid": person.prolific_pid, "sequence": person.sequence,
            "created_at": iso_utc(person.created_at), "consented": person.consented_at is not None,
            "completed": person.completed_at is not None, "simulated": bool(person.simulated),
            "answered": 0, "total": 0, "scores": [],
            "attention_passed": None, "replayed_trials": 0, "implausible_trials": 0})
        p["total"] += 1
        if trial.answered_at is None:
            continue
        p["answered"] += 1
        p["replayed_trials"] += (trial.plays or 0) > 1
        p["implausible_trials"] += bool(trial.implausible_timing)
        if trial.role == "attention":
            p["attention_passed"] = bool(trial.correct)
        elif trial.role == "main" and trial_exclusion(definition, trial) is None:
            p["scores"].append(trial.score)
        if trial.role != "practice" and ((trial.plays or 0) > 1 or trial.implausible_timing):
            flagged.append({"participant_id": person.id, "trial_id": trial.id, "position": trial.position,
                            "role": trial.role, "plays": trial.plays, "implausible_timing": trial.implausible_timing,
                            "t_pause": trial.t_pause, "excluded": trial_exclusion(definition, trial)})
    # A person is left out for the attention check or (unless include_partial) an unfinished session.
    for p in participants.values():
        p["exclusion"] = ("failed the attention check" if definition.exclude_failed_attention
                          and p["attention_passed"] is False else
                          "did not complete" if not definition.include_partial and not p["completed"] else None)
    counted = {pid for pid, p in participants.items() if p["exclusion"] is None}
    # Per condition, and per condition and scenario variant: the counterbalancing shows every
    # condition on every variant equally often across participants, so the variant cells say how
    # much the scene matters. One pass over the counted study trials fills both.
    by_condition: dict[tuple, tuple[list, list]] = {}
    by_variant: dict[tuple, tuple[list, list]] = {}
    for t, c, person in rows:
        if (t.role == "main" and t.answered_at is not None and person.id in counted
                and trial_exclusion(definition, t) is None):
            for cells, key in ((by_condition, (c.planner, c.viewpoint)),
                               (by_variant, (c.planner, c.viewpoint, c.scenario_index))):
                scores, correct = cells.setdefault(key, ([], []))
                scores.append(t.score)
                correct.append(1.0 if t.correct else 0.0)  # an answered trial's verdict (never None)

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
    for p in participants.values():
        summary = summarize(p.pop("scores"))
        people.append({**p, "mean_score": summary.mean, "excluded": p["exclusion"] is not None})
    built = {c.planner for c in active_clips(session, study) if c.role == "main"}
    missing = [{"planner": name, "hint": planner_hint(name)} for name in definition.planners if name not in built]
    return {
        "study": study.slug, "title": study.title,
        "planners": list(definition.planners), "viewpoints": list(definition.viewpoints),
        "scenarios": names, "conditions": conditions, "condition_variants": condition_variants,
        "ci_method": CI_METHOD, "population": population,
        "counting": {"participants": population, "include_simulated": definition.include_simulated,
                     "include_partial": definition.include_partial,
                     "exclude_failed_attention": definition.exclude_failed_attention,
                     "exclude_replayed": definition.exclude_replayed,
                     "exclude_implausible_timing": definition.exclude_implausible_timing},
        "participants": people, "flagged_trials": flagged,
        "progress": {
            "participants": len(people), "consented": sum(p["consented"] for p in people),
            "completed": sum(p["completed"] for p in people),
            "trials_answered": sum(p["answered"] for p in people), "trials_total": sum(p["total"] for p in people),
            "excluded": sum(p["exclusion"] == "failed the attention check" for p in people),
            "counted": len(counted), "flagged_trials": len(flagged)},
        # How many people and model participants the study has, whichever population is counted.
        "populations": {"human": len(human_ids), "simulated": len(simulated_ids)},
        "missing_planners": missing,
    }
