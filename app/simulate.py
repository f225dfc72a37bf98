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
clips (``/api/researcher/studies/{slug}/clips``), the trajectory each motion was rendered from,
stored with its clip on the server (``/api/researcher/clips/{id}/motion``, ``study.clip_motions``;
fetched once per motion, both colour renderings share it) and, per trial, which clip it shows
in which colours (``/api/researcher/sessions/{id}/trials/{id}/stimulus``). Nothing is planned or
read from disk here, so the simulator works against any URL whose token it holds, from any
machine. A motion whose length disagrees with its clip's is reported.

The waits are real (``asyncio.sleep``): the server flags an answer sooner after playback start
than its pause time as implausible, so a model that does not wait is caught like a script.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from study.model_observer import Decision, ModelParticipant, ObserverConfig, Stimulus

SIMULATED_HEADER = "X-Legible-Simulated"
USER_AGENT = "legible-model-participant/1"
# A clip whose stored motion differs in length by more than this (s) from the clip: warned.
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
async def fetch_motions(api: _Api, clips: list[dict[str, Any]],
                        on_progress: Callable[[int, int], None] | None = None) -> tuple[dict[str, tuple], list[str]]:
    """clip id -> (trajectory, viewpoint, fps, duration) for every clip, each motion fetched once
    from the server; and warnings (motions whose length disagrees with their clip's)."""
    from robot.viewpoint import Viewpoint
    from study.clip_motions import trajectory_from_json

    by_motion: dict[str, list[dict[str, Any]]] = {}
    for clip in clips:
        by_motion.setdefault(clip.get("motion_id") or clip["clip_id"], []).append(clip)
    out: dict[str, tuple] = {}
    warnings: list[str] = []
    for k, group in enumerate(by_motion.values()):
        motion = await api.call("GET", f"/api/researcher/clips/{group[0]['clip_id']}/motion", researcher=True)
        trajectory = trajectory_from_json(motion)
        for clip in group:
            if abs(trajectory.duration - clip["duration"]) > DURATION_TOLERANCE_S:
                warnings.append(f"clip {clip['clip_id']}: its stored motion lasts {trajectory.duration:.2f} s, the "
                                f"clip {clip['duration']:.2f} s")
            out[clip["clip_id"]] = (trajectory, Viewpoint.parse(clip["viewpoint"]), clip["fps"], clip["duration"])
        if on_progress:
            on_progress(k + 1, len(by_motion))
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


@dataclass
class ConsentTurn:
    """Consent in participant order: participant k consents once k - 1 has (or has failed), so
    participant k of a fresh study always takes the k-th sequence number (its Latin-square row,
    scenario rotation and colour version) and a simulated study's predictions are reproducible
    from its seed. Only the consents wait on each other; the trials run concurrently."""

    previous: asyncio.Event | None
    done: asyncio.Event


async def run_participant(api: _Api, slug: str, index: int, model: ModelParticipant, motions: dict[str, tuple],
                          questionnaire: list[dict], on_trial: Callable[[], None] | None = None,
                          turn: ConsentTurn | None = None) -> ParticipantResult:
    """One model participant's whole session, request by request as the participant page."""
    result = ParticipantResult(index)
    started = time.monotonic()
    try:
        await api.call("GET", f"/api/studies/{slug}")
        state = await api.call("POST", f"/api/studies/{slug}/sessions", {}, researcher=True,
                               headers={SIMULATED_HEADER: "1"})
        pid = result.participant_id = state["participant_id"]
        base = f"/api/sessions/{pid}"
        if turn is not None and turn.previous is not None:
            await turn.previous.wait()
        try:
            state = await api.call("POST", f"{base}/consent")
        finally:
            if turn is not None:
                turn.done.set()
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
    finally:
        if turn is not None:  # a participant that failed before its consent must not hold up the next
            turn.done.set()
    result.seconds = time.monotonic() - started
    return result


async def _take_trial(api: _Api, base: str, trial_id: str, decision: Decision, duration: float) -> None:
    """Play, wait in real time, pause (when it pauses), answer: the page's requests."""
    path = f"{base}/trials/{trial_id}"
    await api.call("POST", f"{path}/play")
    play_start = time.monotonic()
    if decision.paused and decision.t_pause is not None:  # a pause always has its media time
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
                   config: ObserverConfig = ObserverConfig(),
                   on_progress: Callable[[str, int, int], None] | None = None,
                   request_timeout_s: float = 60.0) -> SimulationReport:
    """Run ``participants`` model participants concurrently against the study at ``url``.
    Participant k draws everything from ``numpy.random.default_rng((seed, k))`` and consents k-th
    (``ConsentTurn``), so on a study nobody else is taking, its result depends on the seed alone."""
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

        def fetching(done: int, total: int) -> None:
            if on_progress:
                on_progress("motions", done, total)

        motions, warnings = await fetch_motions(api, clips, fetching)
        trials_done = 0
        expected = participants * (len(definition.slots()) + (definition.practice is not None)
                                   + (definition.attention is not None))

        def on_trial() -> None:
            nonlocal trials_done
            trials_done += 1
            if on_progress:
                on_progress("trials", trials_done, expected)

        models = [ModelParticipant.draw(np.random.default_rng((seed, k)), config) for k in range(participants)]
        consented = [asyncio.Event() for _ in models]
        turns = [ConsentTurn(consented[k - 1] if k else None, consented[k]) for k in range(participants)]
        results = await asyncio.gather(*(run_participant(api, slug, k, m, motions, info["questionnaire"], on_trial,
                                                         turns[k]) for k, m in enumerate(models)))
    return SimulationReport(list(results), time.monotonic() - started, warnings)
