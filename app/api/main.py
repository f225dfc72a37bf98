"""The app factory: ``create_app(settings)`` wires the database, the routers and the pages."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles
from sqlalchemy.engine import Engine

from app.api.routers import pages, participant, researcher
from app.api.settings import Settings
from study.db import make_engine
from study.service import ServiceError

STATUS = {"not_found": 404, "conflict": 409, "invalid": 422, "forbidden": 403}


class BodyLimit:
    """Refuse request bodies larger than ``limit`` bytes with 413, declared or streamed."""

    def __init__(self, app, limit: int):
        self.app, self.limit = app, limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = dict(scope.get("headers") or [])
        declared = headers.get(b"content-length")
        if declared is not None and (not declared.isdigit() or int(declared) > self.limit):
            return await _too_large(self.limit, scope, receive, send)
        seen = 0

        async def limited_receive():
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    raise _BodyTooLarge()
            return message

        try:
            await self.app(scope, limited_receive, send)
        except _BodyTooLarge:
            await _too_large(self.limit, scope, receive, send)


class _BodyTooLarge(Exception):
    pass


async def _too_large(limit, scope, receive, send):
    await JSONResponse({"detail": f"request body too large (limit {limit} bytes)"}, status_code=413)(scope, receive, send)


def _readable(errors: list[dict]) -> str:
    parts = []
    for e in errors:
        where = ".".join(str(x) for x in e.get("loc", ()) if x != "body")
        parts.append(f"{where or 'body'}: {e.get('msg', 'invalid')}")
    return "; ".join(parts)


def create_app(settings: Settings | None = None, engine: Engine | None = None) -> FastAPI:
    settings = settings or Settings()
    settings.resolve_token()
    app = FastAPI(title="Legible xArm6 study", version="1", docs_url="/api/docs", openapi_url="/api/openapi.json")
    app.state.settings = settings
    app.state.engine = engine or make_engine(settings.database_url, settings.database_schema, settings.data_dir)

    @app.exception_handler(ServiceError)
    async def _service_error(_request: Request, err: ServiceError):
        return JSONResponse({"detail": err.message}, status_code=STATUS.get(err.kind, 400))

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_request: Request, err: RequestValidationError):
        errors = [{k: v for k, v in e.items() if k in ("loc", "msg", "type")} for e in err.errors()]
        return JSONResponse({"detail": _readable(errors), "errors": errors}, status_code=422)

    app.include_router(participant.router)
    app.include_router(researcher.router)
    app.include_router(pages.router)
    app.mount("/static", StaticFiles(directory=settings.static_dir), name="static")
    app.add_middleware(BodyLimit, limit=settings.max_body_bytes)
    return app
