"""Pure ASGI middleware (BaseHTTPMiddleware would wrap errors into 500s).

- ``BodyLimitMiddleware`` counts body bytes as they arrive, so a chunked body cannot bypass the
  limit; a declared Content-Length over the limit is refused before reading anything.
- ``RequestContextMiddleware`` gives every request an id (``X-Request-ID``), logs one structured
  line per request and records per-route metrics.
"""

from __future__ import annotations

import logging
import math
import re
import threading
import time
import uuid
from collections import OrderedDict, deque

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.api.auth_rules import AuthRules
from service.api.errors import problem_bytes, send_problem
from service.api.metrics import Metrics

log = logging.getLogger("service.api.access")
_RID_OK = re.compile(r"^[A-Za-z0-9._-]{1,64}$")
CLIENT_CLOSED = 499  # nginx's code for "client closed request"
KNOWN_METHODS = frozenset({"GET", "HEAD", "POST", "PUT", "DELETE", "PATCH", "OPTIONS"})


class _TooLargeError(Exception):
    pass


async def _send_problem(
    send: Send, status: int, body: bytes, rid: str | None, *, retry_after_s: float | None = None
) -> None:
    headers = [(b"www-authenticate", b'Bearer realm="pcan"')] if status == 401 else []
    if retry_after_s is not None:
        headers.append((b"retry-after", str(max(1, math.ceil(retry_after_s))).encode()))
    if rid:
        headers.append((b"x-request-id", rid.encode()))
    await send_problem(send, status, body, headers)


class FailureLimiter:
    """Wrong API keys per client address in a sliding window; bounded memory (oldest evicted)."""

    MAX_CLIENTS = 10_000

    def __init__(self, max_failures: int, window_s: float) -> None:
        self.max_failures = max_failures
        self.window_s = window_s
        self._seen: OrderedDict[str, deque[float]] = OrderedDict()
        self._lock = threading.Lock()

    def record(self, client: str) -> None:
        now = time.monotonic()
        with self._lock:
            times = self._seen.pop(client, None) or deque(maxlen=self.max_failures)
            times.append(now)
            self._seen[client] = times
            while len(self._seen) > self.MAX_CLIENTS:
                self._seen.popitem(last=False)

    def blocked_for(self, client: str) -> float:
        """Seconds until ``client`` may present keys again (0: now)."""
        with self._lock:
            times = self._seen.get(client)
            if not times or len(times) < self.max_failures:
                return 0.0
            wait = times[0] + self.window_s - time.monotonic()
            return max(0.0, wait)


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
                        problem_bytes(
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
            body = problem_bytes(413, "payload-too-large", "Request body too large", detail, rid)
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
                rid = candidate if _RID_OK.fullmatch(candidate) else None
        rid = rid or uuid.uuid4().hex[:16]
        scope.setdefault("state", {})["request_id"] = rid
        status = 500
        disconnected = False
        started = False
        t0 = time.perf_counter()

        async def receive_watch() -> Message:
            nonlocal disconnected
            message = await receive()
            if message["type"] == "http.disconnect" and not started:
                disconnected = True
            return message

        async def send_with_id(message: Message) -> None:
            nonlocal status, started
            if message["type"] == "http.response.start":
                started = True
                status = message["status"]
                message.setdefault("headers", [])
                message["headers"] = [*message["headers"], (b"x-request-id", rid.encode())]
            if disconnected:
                return  # nobody is listening; the answer would only raise in the server
            await send(message)

        try:
            await self.app(scope, receive_watch, send_with_id)
        except Exception:
            if not disconnected:
                raise
        finally:
            if disconnected:
                status = CLIENT_CLOSED  # the client hung up mid-request: not a server error
            elapsed = time.perf_counter() - t0
            # Label values from closed sets only: a client choosing the method or the path must
            # not be able to grow /metrics (one series per distinct value, never freed).
            route = scope.get("route")
            route_path = getattr(route, "path", None) or "unmatched"
            raw_method = scope.get("method", "")
            method = raw_method if raw_method in KNOWN_METHODS else "other"
            code = str(status) if 100 <= status <= 599 else "other"
            self.metrics.requests.labels(route=route_path, method=method, status=code).inc()
            self.metrics.latency.labels(route=route_path, method=method).observe(elapsed)
            if status >= 400:
                self.metrics.errors.labels(status=code).inc()
            log.info(
                "request",
                extra={
                    "request_id": rid,
                    "method": raw_method[:16],
                    "path": str(scope.get("path"))[:256],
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

    def __init__(self, app: ASGIApp, auth, rules: AuthRules) -> None:
        self.app = app
        self.auth = auth
        self.rules = rules  # built once from the routes (service/api/auth_rules.py)
        self.failures = FailureLimiter(auth.max_failures, auth.failure_window_s)

    def _needs(self, method: str, path: str) -> str | None:
        """'admin', 'write' or 'read': the key the route needs; None: an open route."""
        return self.rules.kind(method, path)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        from service.api.deps import check_key

        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        kind = self._needs(scope.get("method", ""), scope.get("path", ""))
        if kind is not None:
            # the peer's address (uvicorn rewrites it from X-Forwarded-For only when the
            # api.trust_forwarded setting says so)
            client = (scope.get("client") or ("unknown", 0))[0]
            key = None
            for name, value in scope.get("headers", []):
                if name == b"x-api-key" and value:
                    key = value.decode("latin-1")
                elif name == b"authorization" and key is None:
                    scheme, _, cred = value.decode("latin-1").partition(" ")
                    if scheme.lower() == "bearer" and cred.strip():
                        key = cred.strip()
            denied = check_key(self.auth, key, write=kind != "read", admin=kind == "admin")
            # a blocked address still passes with a right key: a lock-out must not let one
            # client shut another out of its own service
            wait = self.failures.blocked_for(client) if denied else 0.0
            if wait > 0:
                rid = scope.get("state", {}).get("request_id")
                detail = "too many wrong API keys from this address; retry later"
                body = problem_bytes(429, "too-many-requests", "Too many requests", detail, rid)
                await _send_problem(send, 429, body, rid, retry_after_s=wait)
                return
            if denied and denied[0] == 401 and key is not None:
                self.failures.record(client)
            if denied:
                rid = scope.get("state", {}).get("request_id")
                type_, title = (
                    ("unauthorized", "Missing or invalid API key")
                    if denied[0] == 401
                    else ("forbidden", "Not allowed")
                )
                body = problem_bytes(denied[0], type_, title, denied[1], rid)
                await _send_problem(send, denied[0], body, rid)
                return
        await self.app(scope, receive, send)
