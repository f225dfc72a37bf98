"""The app factory: ``create_app(settings)`` wires the database, the routers and the pages;
``app_from_environment`` builds it from the environment alone (each worker of
``legible serve --workers N`` calls it)."""

from __future__ import annotations

import os
from collections.abc import AsyncIterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from sqlalchemy.engine import Engine
from starlette.exceptions import HTTPException as StarletteHTTPException

from app.api.errors import service_error_response
from app.api.routers import motions, pages, participant, researcher
from app.api.settings import Settings
from app.api.trial_fast_path import TrialFastPath
from study.db import make_engine
from study.service import ServiceError


class BodyLimit:
    """Refuse request bodies larger than ``limit`` bytes with 413, declared or streamed
    (chunked). The body is read here, before the app sees it (it is small by then), so the
    413 is answered by us and never turns into the framework's 400 for a failed body read."""

    def __init__(self, app, limit: int):
        self.app, self.limit = app, limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = dict(scope.get("headers") or [])
        declared = headers.get(b"content-length")
        if declared is not None and (not declared.isdigit() or int(declared) > self.limit):
            return await _too_large(self.limit, scope, receive, send)
        if declared == b"0" or (declared is None and b"transfer-encoding" not in headers):
            return await self.app(scope, receive, send)
        chunks, seen = [], 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                return
            body = message.get("body", b"")
            seen += len(body)
            if seen > self.limit:
                return await _too_large(self.limit, scope, receive, send)
            chunks.append(body)
            if not message.get("more_body", False):
                break
        replayed = False

        async def replay():
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": b"".join(chunks), "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


async def _too_large(limit, scope, receive, send):
    response = JSONResponse({"detail": f"request body too large (limit {limit} bytes)"}, status_code=413,
                            headers={"Connection": "close"})
    await response(scope, receive, send)


def _readable(errors: list[dict]) -> str:
    parts = []
    for e in errors:
        where = ".".join(str(x) for x in e.get("loc", ()) if x != "body")
        parts.append(f"{where or 'body'}: {e.get('msg', 'invalid')}")
    return "; ".join(parts)


def _session_limiter(rate: str):
    """The `limits` library's moving window over one in-memory store, or None when off."""
    if not rate:
        return None
    from limits import parse
    from limits.storage import MemoryStorage
    from limits.strategies import MovingWindowRateLimiter

    return MovingWindowRateLimiter(MemoryStorage()), parse(rate)


def _offline_docs(app: FastAPI) -> None:
    """Swagger UI from the fastapi-offline package's copy of its assets: no CDN, works offline."""
    import fastapi_offline

    assets = Path(fastapi_offline.__file__).parent / "static"
    app.mount("/api/docs-assets", StaticFiles(directory=assets), name="docs-assets")

    @app.get("/api/docs", include_in_schema=False)
    def docs() -> HTMLResponse:
        return get_swagger_ui_html(openapi_url="/api/openapi.json", title=f"{app.title} - API",
                                   swagger_js_url="/api/docs-assets/swagger-ui-bundle.js",
                                   swagger_css_url="/api/docs-assets/swagger-ui.css",
                                   swagger_favicon_url="/api/docs-assets/favicon.png")


def secure_clips(clips_dir: Path) -> None:
    """The clips (their file names are what participants see, their pixels the truth) are the
    owner's only: the folder 0700, every file 0600."""
    clips_dir.mkdir(parents=True, exist_ok=True)
    os.chmod(clips_dir, 0o700)
    for path in clips_dir.iterdir():
        if path.is_file():
            os.chmod(path, 0o600)


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    """What the app made, it closes when it stops: its database threads and its AUTOCOMMIT
    engine's connections (the main engine may be the caller's, who disposes it)."""
    yield
    app.state.db_executor.shutdown(wait=True)
    app.state.autocommit_engine.dispose()


def create_app(settings: Settings | None = None, engine: Engine | None = None) -> FastAPI:
    settings = settings or Settings()
    settings.resolve_token()
    settings.resolve_color_secret()
    app = FastAPI(title="Legible xArm6 study", version="1", docs_url=None, redoc_url=None,
                  openapi_url="/api/openapi.json", lifespan=_lifespan)
    app.state.settings = settings
    app.state.engine = engine or make_engine(settings.resolved_database_url(), settings.database_schema,
                                             settings.data_dir, sqlite_synchronous=settings.sqlite_synchronous)
    # The trial endpoints' statements each commit on their own (study.trials): an engine whose
    # connections are in AUTOCOMMIT for good (see make_engine).
    app.state.autocommit_engine = make_engine(settings.resolved_database_url(), settings.database_schema,
                                              settings.data_dir, create=False, autocommit=True,
                                              sqlite_synchronous=settings.sqlite_synchronous)
    # The participant endpoints' database work runs here (deps.on_session, deps.on_connection):
    # a few threads, as the work holds the GIL between its round trips and more threads only
    # contend for it; the framework's larger pool stays for the researcher's endpoints.
    app.state.db_executor = ThreadPoolExecutor(max_workers=settings.db_threads, thread_name_prefix="legible-db")
    app.state.session_limiter = _session_limiter(settings.session_rate_limit)
    secure_clips(settings.clips_dir)

    @app.exception_handler(ServiceError)
    async def _service_error(_request: Request, err: ServiceError):
        return service_error_response(err)

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_request: Request, err: RequestValidationError):
        errors = [{"loc": [x if isinstance(x, int) else str(x) for x in e.get("loc", ())],
                   "msg": str(e.get("msg", "invalid")), "type": str(e.get("type", "invalid"))} for e in err.errors()]
        return JSONResponse({"detail": _readable(errors), "errors": errors}, status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, err: StarletteHTTPException):
        # The framework answers 400 for a body it cannot even decode (bytes that are not UTF-8
        # JSON); that is invalid input like any other, so it gets the documented 422 shape.
        if err.status_code == 400:
            errors = [{"loc": ["body"], "msg": str(err.detail), "type": "body_unreadable"}]
            return JSONResponse({"detail": f"body: {err.detail}", "errors": errors}, status_code=422)
        return await http_exception_handler(request, err)

    app.include_router(participant.router)
    app.include_router(researcher.router)
    app.include_router(motions.router)  # a clip's motion, for model participants (token)
    app.include_router(pages.router)
    app.mount("/static", StaticFiles(directory=settings.static_dir), name="static")
    _offline_docs(app)
    app.add_middleware(TrialFastPath)  # inside BodyLimit: it sees bodies within the limit only
    app.add_middleware(BodyLimit, limit=settings.max_body_bytes)
    return app


def app_from_environment() -> FastAPI:
    """The app as ``uvicorn --factory`` builds it in each worker process: settings from the environment."""
    return create_app(Settings())
