"""How the service answers a refused request (``study.service.ServiceError``): the status for
its kind and the documented body (``schemas.ErrorBody``; 422 with ``errors`` as well)."""

from __future__ import annotations

from typing import Any

from starlette.responses import JSONResponse

from study.service import ServiceError

STATUS = {"not_found": 404, "conflict": 409, "invalid": 422, "forbidden": 403, "rate_limited": 429}
RETRY_AFTER_S = "60"


def service_error_response(err: ServiceError) -> JSONResponse:
    code = STATUS.get(err.kind, 400)
    headers = {"Retry-After": str(err.retry_after or RETRY_AFTER_S)} if code == 429 else None
    body: dict[str, Any] = {"detail": err.message}
    if code == 422:  # one shape for every 422: a value the request's rules refuse
        body["errors"] = [{"loc": ["body"], "msg": err.message, "type": "value_error"}]
    return JSONResponse(body, status_code=code, headers=headers)
