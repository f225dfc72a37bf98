"""The four trial requests (GET trial, POST play, pause, answer: every answer sends all four)
answered without FastAPI's per-request machinery.

Profiled on the real server, FastAPI spent more CPU on each of these small requests than the
database did: matching the route, resolving parameters (dozens of type checks per parameter,
per request), the dependency exit stack and response validation. This ASGI layer sits in
front of the router and answers a trial request itself when it is well formed: the same
path patterns as the routes' (``OpaqueId``), the same request models (``PauseRequest``,
``AnswerRequest``), the same study.trials functions on the same AUTOCOMMIT engine and
executor, the same response models, and ServiceError answered by the app's own handler. It
never decides anything the routes would not: a request it does not recognise - another
method, another content type, a body the models refuse, ids outside the pattern - goes on
to FastAPI untouched, which answers it as always (422, 404, 405, ...). The routes stay the
documented API (OpenAPI is made from them) and its reference implementation; the API tests
run through both paths.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from typing import Any

from pydantic import BaseModel, ValidationError
from sqlalchemy import Connection
from starlette.responses import Response
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.api.deps import run_on_connection
from app.api.errors import service_error_response
from app.api.schemas import AnswerRequest, AnswerResult, PauseRequest, PauseResult, PlayResult, TrialInfo
from study import trials
from study.service import ServiceError

_ID = r"([A-Za-z0-9_\-]{1,64})"  # OpaqueId: the routes' pattern and max_length
_CURRENT = re.compile(rf"/api/sessions/{_ID}/trial")
_STEP = re.compile(rf"/api/sessions/{_ID}/trials/{_ID}/(play|pause|answer)")
_RESULTS: dict[str, type[BaseModel]] = {"trial": TrialInfo, "play": PlayResult, "pause": PauseResult,
                                        "answer": AnswerResult}

Work = Callable[[Connection], dict[str, Any]]


class TrialFastPath:
    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope.get("root_path"):
            return await self.app(scope, receive, send)
        method, path = scope["method"], scope["path"]
        if method == "GET" and (current := _CURRENT.fullmatch(path)):
            participant_id = current[1]
            return await self._answer(scope, receive, send, "trial",
                                      lambda conn: trials.current_trial(conn, participant_id))
        step = _STEP.fullmatch(path) if method == "POST" else None
        if step is None:
            return await self.app(scope, receive, send)
        participant_id, trial_id, kind = step[1], step[2], step[3]
        if kind == "play":
            return await self._answer(scope, receive, send, kind,
                                      lambda conn: trials.play(conn, participant_id, trial_id))
        body, replay = await _read_body(receive)
        work = _step_work(kind, participant_id, trial_id, body, _content_type(scope))
        if work is None:  # not a body the route would accept: FastAPI answers (its 422)
            return await self.app(scope, replay, send)
        return await self._answer(scope, replay, send, kind, work)

    async def _answer(self, scope: Scope, receive: Receive, send: Send, kind: str, work: Work) -> None:
        response: Response
        try:
            result = await run_on_connection(scope["app"].state, work)
        except ServiceError as err:
            response = service_error_response(err)
        else:
            # As FastAPI serialises a response_model: validated, then dumped as JSON.
            model = _RESULTS[kind]
            response = Response(model.model_validate(result).model_dump_json().encode(),
                                media_type="application/json")
        await response(scope, receive, send)


def _step_work(kind: str, participant_id: str, trial_id: str, body: bytes, content_type: str) -> Work | None:
    """The work of a pause or an answer, or None when the body is not one the route accepts."""
    if content_type != "application/json":
        return None
    try:
        data = json.loads(body)
        if kind == "pause":
            pause = PauseRequest.model_validate(data)
            return lambda conn: trials.pause(conn, participant_id, trial_id, pause.t_pause)
        answer = AnswerRequest.model_validate(data)
    except (ValueError, ValidationError):  # undecodable JSON (ValueError) or refused by the model
        return None
    return lambda conn: trials.answer(conn, participant_id, trial_id, answer.paused, answer.t_pause, answer.guess,
                                      answer.reaction_time_ms)


def _content_type(scope: Scope) -> str:
    for name, value in scope["headers"]:
        if name == b"content-type":
            return value.decode("latin-1").strip().lower()
    return ""


async def _read_body(receive: Receive) -> tuple[bytes, Receive]:
    """The whole body, and a receive that hands it on once more (for FastAPI, if it answers)."""
    chunks = []
    while True:
        message = await receive()
        if message["type"] != "http.request":
            break
        chunks.append(message.get("body", b""))
        if not message.get("more_body", False):
            break
    body = b"".join(chunks)
    replayed = False

    async def replay() -> Message:
        nonlocal replayed
        if not replayed:
            replayed = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return body, replay
