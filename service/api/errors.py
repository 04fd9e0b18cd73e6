"""One error body shape for every failure, and the one table from domain errors to HTTP codes.

Body (RFC 9457 problem details, trimmed): ``{"type", "title", "status", "detail", "field"}``.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Awaitable, Callable, MutableMapping, Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.requests import ClientDisconnect

from service.errors import PcanError

log = logging.getLogger(__name__)

PROBLEM_MEDIA_TYPE = "application/problem+json"


class Problem(BaseModel):
    type: str
    title: str
    status: int
    detail: str
    field: str | None = None
    request_id: str | None = None


def problem_body(
    status: int,
    type_: str,
    title: str,
    detail: str,
    field: str | None = None,
    request_id: str | None = None,
) -> dict[str, Any]:
    """The one problem body (every error answer, whichever layer sends it)."""
    return Problem(
        type=type_, title=title, status=status, detail=detail, field=field, request_id=request_id
    ).model_dump()


def problem_bytes(
    status: int, type_: str, title: str, detail: str, request_id: str | None = None
) -> bytes:
    """The problem body as JSON bytes, for the ASGI middlewares that answer before a route."""
    return json.dumps(problem_body(status, type_, title, detail, None, request_id)).encode()


async def send_problem(
    send: Callable[[MutableMapping[str, Any]], Awaitable[None]],
    status: int,
    body: bytes,
    headers: Sequence[tuple[bytes, bytes]] = (),
) -> None:
    """Send a whole problem answer on an ASGI ``send``: its status, type, length and
    ``headers``."""
    start = [
        (b"content-type", PROBLEM_MEDIA_TYPE.encode()),
        (b"content-length", str(len(body)).encode()),
        *headers,
    ]
    await send({"type": "http.response.start", "status": status, "headers": start})
    await send({"type": "http.response.body", "body": body})


def problem_response(
    status: int,
    type_: str,
    title: str,
    detail: str,
    field: str | None = None,
    request: Request | None = None,
) -> JSONResponse:
    """Render one problem body."""
    rid = getattr(request.state, "request_id", None) if request is not None else None
    body = problem_body(status, type_, title, detail, field, rid)
    return JSONResponse(body, status_code=status, media_type=PROBLEM_MEDIA_TYPE)


_HTTP_TITLES = {
    400: ("bad-request", "Bad request"),
    401: ("unauthorized", "Missing or invalid API key"),
    403: ("forbidden", "Not allowed"),
    404: ("not-found", "Not found"),
    405: ("method-not-allowed", "Method not allowed"),
    409: ("conflict", "Conflict"),
    413: ("payload-too-large", "Request body too large"),
    415: ("unsupported-media-type", "Unsupported media type"),
    422: ("invalid-request", "Invalid request"),
    429: ("too-many-requests", "Too many requests"),
    503: ("not-ready", "Service not ready"),
    504: ("timeout", "Request timed out"),
}


def install_error_handlers(app: FastAPI) -> None:
    """Map domain errors, validation errors and HTTP errors to the problem body."""

    @app.exception_handler(PcanError)
    async def _domain(request: Request, exc: PcanError) -> JSONResponse:
        if exc.status >= 500:
            log.error("server-side error: %s", exc.detail)
        response = problem_response(exc.status, exc.type, exc.title, exc.detail, exc.field, request)
        retry_after = getattr(exc, "retry_after_s", None)
        if retry_after is not None:
            response.headers["Retry-After"] = str(max(1, math.ceil(retry_after)))
        return response

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = exc.errors()
        first = errors[0] if errors else {}
        loc = [str(p) for p in first.get("loc", ()) if p not in ("body", "query", "path", "header")]
        field = ".".join(loc) or None
        detail = "; ".join(
            f"{'.'.join(str(p) for p in e.get('loc', ())[1:]) or 'request'}: {e.get('msg')}"
            for e in errors[:5]
        )
        return problem_response(422, "invalid-request", "Invalid request", detail, field, request)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        type_, title = _HTTP_TITLES.get(exc.status_code, ("http-error", "HTTP error"))
        response = problem_response(exc.status_code, type_, title, str(exc.detail), None, request)
        if exc.headers:
            response.headers.update(exc.headers)
        return response

    @app.exception_handler(ClientDisconnect)
    async def _gone(request: Request, exc: ClientDisconnect) -> JSONResponse:
        # The client hung up mid-body: nothing to answer and nothing wrong with the server.
        log.info("client disconnected before the request body was read")
        return problem_response(
            499,
            "client-closed-request",
            "Client closed request",
            "client disconnected",
            None,
            request,
        )

    @app.exception_handler(Exception)
    async def _unhandled(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error")
        return problem_response(
            500,
            "internal-error",
            "Internal server error",
            "an unexpected error occurred",
            None,
            request,
        )
