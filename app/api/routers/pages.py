"""The HTML pages: the participant's page (no token) and the researcher dashboard (token)."""

from __future__ import annotations

import secrets
from typing import Annotated
from urllib.parse import urlencode

from fastapi import APIRouter, Path, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse

from app.api.deps import DB, releases_db, token_from
from study import service

router = APIRouter(tags=["pages"])
Slug = Annotated[str, Path(max_length=64, pattern=r"^[a-z0-9][a-z0-9_-]*$")]


@router.get("/", include_in_schema=False)
def root(request: Request):
    query = urlencode(list(request.query_params.multi_items()))
    target = f"/study/{request.app.state.settings.default_study}" + (f"?{query}" if query else "")
    return RedirectResponse(target, status_code=307)


@router.get("/study/{slug}", include_in_schema=False)
@releases_db
def participant_page(slug: Slug, db: DB, request: Request):
    service.get_study(db, slug)
    return FileResponse(request.app.state.settings.static_dir / "participant.html",
                        headers={"Cache-Control": "no-store"})


@router.get("/researcher", include_in_schema=False)
def dashboard(request: Request):
    given = token_from(request)
    if not given or not secrets.compare_digest(given.encode(), request.app.state.settings.token.encode()):
        return HTMLResponse("<!doctype html><title>Token required</title><p>The researcher dashboard needs "
                            "the token: open <code>/researcher?token=TOKEN</code> (printed by "
                            "<code>legible serve</code>, stored in <code>data/token</code>).</p>",
                            status_code=401 if not given else 403)
    return FileResponse(request.app.state.settings.static_dir / "dashboard.html",
                        headers={"Cache-Control": "no-store", "Referrer-Policy": "no-referrer"})
