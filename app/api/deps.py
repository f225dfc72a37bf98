"""Dependencies: a database session per request, the researcher token check, the participant."""

from __future__ import annotations

import secrets
from typing import Annotated, Iterator

from fastapi import Depends, HTTPException, Path, Request
from sqlmodel import Session

from study import service
from study.models import Participant


def get_db(request: Request) -> Iterator[Session]:
    with Session(request.app.state.engine) as session:
        yield session


DB = Annotated[Session, Depends(get_db)]


def token_from(request: Request) -> str | None:
    header = request.headers.get("authorization", "")
    if header.lower().startswith("bearer "):
        return header[7:].strip()
    return request.query_params.get("token")


def require_researcher(request: Request) -> None:
    """Researcher endpoints: ``Authorization: Bearer TOKEN`` or ``?token=TOKEN``."""
    given = token_from(request)
    if not given:
        raise HTTPException(401, "researcher token required (Authorization: Bearer TOKEN, or ?token=TOKEN)",
                            headers={"WWW-Authenticate": "Bearer"})
    if not secrets.compare_digest(given.encode(), request.app.state.settings.token.encode()):
        raise HTTPException(403, "wrong researcher token")


Researcher = Depends(require_researcher)


def get_participant(db: DB, participant_id: Annotated[str, Path(max_length=64)]) -> Participant:
    return service.get_participant(db, participant_id)


CurrentParticipant = Annotated[Participant, Depends(get_participant)]
