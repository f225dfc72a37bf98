"""Model participants take a running study through its HTTP API, as a browser would.

Each model participant (``study.model_observer.ModelParticipant``) makes the requests
``static/participant.js`` makes, in its order: the study's texts, a new session, consent, then
per trial the trial, its video, play, a real-time wait until its pause time, pause, answer and
the session state; then the questionnaire (when the study has one) and completion. Its answers
are stored, scored and counterbalanced like a person's. Its session is created with the
header ``X-Legible-Simulated: 1`` and the researcher token, which marks the participant as
simulated: left out of the human aggregates, marked in the CSV.

Where the motion comes from. The participant API says nothing about a clip, by design; a model
needs the motion it shows. The simulator asks the researcher API, with the token: the study's
clips (planner, viewpoint, scene, fps; ``/api/researcher/studies/{slug}/clips``) and, per trial,
which clip it shows in which colours (``/api/researcher/sessions/{id}/trials/{id}/stimulus``).
The catalogue keeps no trajectory beside a clip, so the simulator plans each clip's motion
once, locally, with the same planners and study timing the catalogue rendered it with (run it
from the checkout that serves the study); a motion whose length disagrees with its clip's is
reported. Nothing else is read from the server's disk, so the simulator works against any URL
whose token it holds.

The waits are real (``asyncio.sleep``): the server flags an answer sooner after playback start
than its pause time as implausible, so a model that does not wait is caught like a script.
"""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from study.model_observer import Decision, ModelParticipant, ObserverConfig, Stimulus

SIMULATED_HEADER = "X-Legible-Simulated"
USER_AGENT = "legible-model-participant/1"
# A clip whose re-planned motion differs in length by more than this (s) from the clip: warned.
DURATION_TOLERANCE_S = 0.1


class SimulationError(RuntimeError):
    pass


@dataclass
class ParticipantResult:
    index: int
    participant_id: str | None = None
    completed: bool = False
    error: str | None = None
    decisions: list[dict[str, Any]] = field(default_factory=list)
    seconds: float = 0.0


@dataclass
class SimulationReport:
    participants: list[ParticipantResult]
    seconds: float
    warnings: list[str] = field(default_factory=list)

    @property
    def completed(self) -> int:
        return sum(p.completed for p in self.participants)

    @property
    def failed(self) -> list[ParticipantResult]:
        return [p for p in self.participants if not p.completed]


# ---------------------------------------------------------------------- motions
def shown_motion(planner, scenario, definition):
    """The motion a clip shows: the planner's, on the study's timing and clip length, as the
    catalogue renders it (``study.clip_pipeline.study_timed``)."""
    from study.clip_pipeline import study_timed

    return study_timed(planner.plan(scenario), definition)


def plan_clips(clips: list[dict[str, Any]], definition, planners: dict | None = None,
               on_progress: Callable[[int, int, str], None] | None = None) -> tuple[dict[str, tuple], list[str]]:
    """clip id -> (trajectory, viewpoint, fps, duration) for every clip, each distinct motion
    planned once; and warnings (motions whose length disagrees with their clip's)."""
    from robot.scenario import Scenario
    from robot.viewpoint import Viewpoint
    from study.planner_loading import load_planner

    motions: dict[tuple, Any] = {}
    out, warnings, loaded = {}, [], {}
    for k, clip in enumerate(clips):
        if on_progress:
            on_progress(k, len(clips), f"planning clip {k + 1}/{len(clips)}")
        key = (clip["planner"], json.dumps(clip["scenario_detail"], sort_keys=True))
        if key not in motions:
            if clip["planner"] not in loaded:
                loaded[clip["planner"]] = load_planner(clip["planner"], planners, definition.options_for(clip["planner"]))
            scenario = Scenario.from_dict(clip["scenario_detail"])
            motions[key] = shown_motion(loaded[clip["planner"]], scenario, definition)
        trajectory = motions[key]
        if abs(trajectory.duration - clip["duration"]) > DURATION_TOLERANCE_S:
            warnings.append(f"clip {clip['clip_id']}: the re-planned motion lasts {trajectory.duration:.2f} s, the "
                            f"clip {clip['duration']:.2f} s (are the planners the server's?)")
        out[clip["clip_id"]] = (trajectory, Viewpoint.parse(clip["viewpoint"]), clip["fps"], clip["duration"])
    if on_progress:
        on_progress(len(clips), len(clips), "motions planned")
    return out, warnings


# ---------------------------------------------------------------------- one participant
class _Api:
    def __init__(self, client, token: str):
        self.client, self.researcher = client, {"Authorization": f"Bearer {token}"}

    async def call(self, method: str, path: str, body: Any = None, researcher: bool = False,
                   headers: dict | None = None, raw: bool = False) -> Any:
        merged = {**(self.researcher if researcher else {}), **(headers or {})}
        response = await self.client.request(method, path, json=body, headers=merged)
        if response.status_code >= 400:
            try:
                detail = response.json().get("detail")
            except ValueError:
                detail = response.text[:200]
            raise SimulationError(f"{method} {path}: {response.status_code} {detail}")
        return response.content if raw else response.json()


async def run_participant(api: _Api, slug: str, index: int, model: ModelParticipant, motions: dict[str, tuple],
                          questionnaire: list[dict], on_trial: Callable[[], None] | None = None) -> ParticipantResult:
    """One model participant's whole session, request by request as the participant page."""
    result = ParticipantResult(index)
    started = time.monotonic()
    try:
        await api.call("GET", f"/api/studies/{slug}")
        state = await api.call("POST", f"/api/studies/{slug}/sessions", {}, researcher=True,
                               headers={SIMULATED_HEADER: "1"})
        pid = result.participant_id = state["participant_id"]
        base = f"/api/sessions/{pid}"
        state = await api.call("POST", f"{base}/consent")
        while state["stage"] == "trials":
            trial = await api.call("GET", f"{base}/trial")
            await api.call("GET", trial["video_url"], raw=True)  # the page loads the clip before playing it
            shown = await api.call("GET", f"/api/researcher/sessions/{pid}/trials/{trial['trial_id']}/stimulus", researcher=True)
            trajectory, viewpoint, fps, duration = motions[shown["clip_id"]]
            colors = {"goal": shown["goal_color"], "distraction": shown["distraction_color"]}
            decision = model.watch(Stimulus.from_trajectory(trajectory, viewpoint, colors, fps, duration))
            await _take_trial(api, base, trial["trial_id"], decision, duration)
            result.decisions.append({"trial_id": trial["trial_id"], "clip_id": shown["clip_id"], "role": shown["role"],
                                     "paused": decision.paused, "t_pause": decision.t_pause, "guess": decision.guess,
                                     "t_decide": decision.t_decide, "lapsed": decision.lapsed})
            if on_trial:
                on_trial()
            state = await api.call("GET", base)
        if state["stage"] == "questionnaire":
            # Required questions get a random option; optional ones are left blank (a model has no age).
            answers = {q["id"]: q["options"][int(model.rng.integers(len(q["options"])))]
                       for q in questionnaire if q.get("required")}
            state = await api.call("POST", f"{base}/questionnaire", {"answers": answers})
        if state["stage"] == "complete":
            state = await api.call("POST", f"{base}/complete")
        result.completed = state["stage"] == "done"
        if not result.completed:
            result.error = f"ended at stage {state['stage']!r}"
    except Exception as err:  # noqa: BLE001  (reported per participant; the others go on)
        result.error = f"{type(err).__name__}: {err}"
    result.seconds = time.monotonic() - started
    return result


async def _take_trial(api: _Api, base: str, trial_id: str, decision: Decision, duration: float) -> None:
    """Play, wait in real time, pause (when it pauses), answer: the page's requests."""
    path = f"{base}/trials/{trial_id}"
    await api.call("POST", f"{path}/play")
    play_start = time.monotonic()
    if decision.paused:
        await asyncio.sleep(decision.t_pause)
        reaction_ms = (time.monotonic() - play_start) * 1000.0
        await api.call("POST", f"{path}/pause", {"t_pause": decision.t_pause})
        body = {"paused": True, "t_pause": decision.t_pause, "guess": decision.guess, "reaction_time_ms": reaction_ms}
    else:
        await asyncio.sleep(duration)  # the clip plays to its end
        body = {"paused": False, "t_pause": None, "guess": decision.guess, "reaction_time_ms": None}
    await api.call("POST", f"{path}/answer", body)


# ---------------------------------------------------------------------- many
async def simulate(url: str, token: str, definition, participants: int, seed: int = 0,
                   config: ObserverConfig = ObserverConfig(), planners: dict | None = None,
                   on_progress: Callable[[str, int, int], None] | None = None,
                   request_timeout_s: float = 60.0) -> SimulationReport:
    """Run ``participants`` model participants concurrently against the study at ``url``.
    Participant k draws everything from ``numpy.random.default_rng((seed, k))``."""
    import httpx

    if participants < 1:
        raise ValueError("participants must be at least 1")
    slug = definition.slug
    started = time.monotonic()
    limits = httpx.Limits(max_connections=min(participants, 100), max_keepalive_connections=min(participants, 100))
    async with httpx.AsyncClient(base_url=url.rstrip("/"), timeout=request_timeout_s, limits=limits,
                                 headers={"User-Agent": USER_AGENT}) as client:
        api = _Api(client, token)
        info = await api.call("GET", f"/api/studies/{slug}")
        clips = await api.call("GET", f"/api/researcher/studies/{slug}/clips", researcher=True)
        if not clips:
            raise SimulationError(f"study {slug!r} has no clips at {url}")

        def planning(done: int, total: int, _text: str) -> None:
            if on_progress:
                on_progress("planning", done, total)

        motions, warnings = await asyncio.to_thread(plan_clips, clips, definition, planners, planning)
        trials_done = 0
        expected = participants * (len(definition.slots()) + (definition.practice is not None)
                                   + (definition.attention is not None))

        def on_trial() -> None:
            nonlocal trials_done
            trials_done += 1
            if on_progress:
                on_progress("trials", trials_done, expected)

        models = [ModelParticipant.draw(np.random.default_rng((seed, k)), config) for k in range(participants)]
        results = await asyncio.gather(*(run_participant(api, slug, k, m, motions, info["questionnaire"], on_trial)
                                         for k, m in enumerate(models)))
    return SimulationReport(list(results), time.monotonic() - started, warnings)
