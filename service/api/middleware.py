"""Pure ASGI middleware (BaseHTTPMiddleware would wrap errors into 500s).

- ``BodyLimitMiddleware`` counts body bytes as they arrive, so a chunked body cannot bypass the
  limit; a declared Content-Length over the limit is refused before reading anything.
- ``RequestContextMiddleware`` gives every request an id (``X-Request-ID``), logs one structured
  line per request and records per-route metrics.
"""

from __future__ import annotations

import json
import logging
import re
import time
import uuid

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.api.errors import PROBLEM_MEDIA_TYPE
from service.api.metrics import Metrics

log = logging.getLogger("service.api.access")
_RID_OK = re.compile(r"^[A-Za-z0-9._-]{1,64}$")


class _TooLargeError(Exception):
    pass


def _problem_bytes(status: int, type_: str, title: str, detail: str, rid: str | None) -> bytes:
    body = {"type": type_, "title": title, "status": status, "detail": detail, "field": None}
    body["request_id"] = rid
    return json.dumps(body).encode()


async def _send_problem(send: Send, status: int, body: bytes, rid: str | None) -> None:
    headers = [(b"www-authenticate", b'Bearer realm="pcan"')] if status == 401 else []
    headers += [
        (b"content-type", PROBLEM_MEDIA_TYPE.encode()),
        (b"content-length", str(len(body)).encode()),
    ]
    if rid:
        headers.append((b"x-request-id", rid.encode()))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})


class BodyLimitMiddleware:
    """Refuse request bodies over ``max_bytes`` with 413, while they are being read."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        rid = scope.get("state", {}).get("request_id")
        detail = f"request body exceeds the limit of {self.max_bytes} bytes"
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = -1
                if declared > self.max_bytes:
                    await _send_problem(
                        send,
                        413,
                        _problem_bytes(
                            413, "payload-too-large", "Request body too large", detail, rid
                        ),
                        rid,
                    )
                    return
        received = 0
        exceeded = False
        response_started = False

        async def limited_receive() -> Message:
            nonlocal received, exceeded
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    exceeded = True
                    raise _TooLargeError()
            return message

        async def guarded_send(message: Message) -> None:
            nonlocal response_started
            if exceeded:
                return  # the app's answer to a truncated body is replaced by our 413
            if message["type"] == "http.response.start":
                response_started = True
            await send(message)

        try:
            await self.app(scope, limited_receive, guarded_send)
        except _TooLargeError:
            pass
        except Exception:
            if not exceeded:
                raise
        if exceeded and not response_started:
            body = _problem_bytes(413, "payload-too-large", "Request body too large", detail, rid)
            await _send_problem(send, 413, body, rid)


class RequestContextMiddleware:
    """Request id, one access-log line per request, per-route metrics."""

    def __init__(self, app: ASGIApp, metrics: Metrics) -> None:
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        rid = None
        for name, value in scope.get("headers", []):
            if name == b"x-request-id":
                candidate = value.decode("latin-1")
                rid = candidate if _RID_OK.match(candidate) else None
        rid = rid or uuid.uuid4().hex[:16]
        scope.setdefault("state", {})["request_id"] = rid
        status = 500
        t0 = time.perf_counter()

        async def send_with_id(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
                message.setdefault("headers", [])
                message["headers"] = [*message["headers"], (b"x-request-id", rid.encode())]
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            elapsed = time.perf_counter() - t0
            route = scope.get("route")
            route_path = getattr(route, "path", None) or "unmatched"
            method = scope.get("method", "")
            self.metrics.requests.labels(route=route_path, method=method, status=str(status)).inc()
            self.metrics.latency.labels(route=route_path, method=method).observe(elapsed)
            if status >= 400:
                self.metrics.errors.labels(status=str(status)).inc()
            log.info(
                "request",
                extra={
                    "request_id": rid,
                    "method": method,
                    "path": scope.get("path"),
                    "route": route_path,
                    "status": status,
                    "duration_ms": round(elapsed * 1e3, 2),
                },
            )


class AuthGateMiddleware:
    """Answer 401/403 before the body is read, so a bad body never hides a missing key.

    FastAPI parses a multipart form before it runs route dependencies; without this gate an
    unauthenticated write with a malformed body would get 400 instead of 401. The route
    dependencies check the same rules again (and document them in OpenAPI).
    """

    def __init__(self, app: ASGIApp, auth) -> None:
        self.app = app
        self.auth = auth

    @staticmethod
    def _needs(method: str, path: str) -> bool | None:
        """True: write key, False: read key, None: open route."""
        if path.startswith("/v1/submaps"):
            return method in ("POST", "PUT", "DELETE", "PATCH")
        if path.startswith("/v1/query") or path == "/v1/info":
            return False
        return None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        from service.api.deps import check_key

        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        write = self._needs(scope.get("method", ""), scope.get("path", ""))
        if write is not None:
            key = None
            for name, value in scope.get("headers", []):
                if name == b"x-api-key" and value:
                    key = value.decode("latin-1")
                elif name == b"authorization" and key is None:
                    scheme, _, cred = value.decode("latin-1").partition(" ")
                    if scheme.lower() == "bearer" and cred.strip():
                        key = cred.strip()
            denied = check_key(self.auth, key, write=write)
            if denied:
                rid = scope.get("state", {}).get("request_id")
                type_, title = (
                    ("unauthorized", "Missing or invalid API key")
                    if denied[0] == 401
                    else ("forbidden", "Not allowed")
                )
                body = _problem_bytes(denied[0], type_, title, denied[1], rid)
                await _send_problem(send, denied[0], body, rid)
                return
        await self.app(scope, receive, send)
