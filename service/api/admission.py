"""Admission control and slow-body protection, in front of the routes that do CPU work.

Each kind of work has a bounded pool: ``slots`` requests run at once, ``queue`` more may wait
(FIFO, at most ``queue_timeout_s``), anything beyond is refused at once with 503 (429 for bulk
ingest) and a ``Retry-After`` estimated from recent slot hold times. Queries get
``worker_threads`` slots; single ingests their own small pool (they share the CPU limiter with
queries); bulk ingest one slot and no queue, run on its own thread at a lower OS priority, so a
long bulk load neither takes a query's worker nor its CPU time.

``AdmissionMiddleware`` admits *before* the route runs, which matters because FastAPI parses a
multipart body before the handler (and its dependencies) start: a request waiting in the queue
holds at most uvicorn's 64 KiB read buffer, a shed one holds nothing (uvicorn discards the rest
of its body while the client sends it, so the client still reads the 503).

A slot is held until the request has answered *and* its worker thread has finished: a thread
abandoned at a timeout still uses a core until its next stage boundary, and the pool counts it.

``BodyTimeoutMiddleware`` answers 408 (and closes) when the next body chunk takes longer than
``body_timeout_s``, so a client that declares 1,000 bytes and sends 100 cannot hold a request.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import os
import re
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Literal, TypeVar

import anyio
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.api.errors import problem_bytes, send_problem
from service.errors import Overloaded
from service.pipeline import STAGES, Cancelled, CancelToken

log = logging.getLogger(__name__)
T = TypeVar("T")

WorkKind = Literal["query", "ingest", "bulk"]
WORK_KINDS: tuple[WorkKind, ...] = ("query", "ingest", "bulk")
SHED_REASONS = ("queue_full", "queue_timeout")
CANCEL_REASONS = ("timeout", "disconnect")
SLOW_CLIENT_REASONS = ("body_timeout", "header_timeout", "drain_timeout", "max_connections")
UNPROCESSED_HEADER = "x-pcan-unprocessed"  # on answers sent before the request body was read
_EWMA = 0.2  # weight of the newest slot hold time in the Retry-After estimate


_MAP_PREFIX = re.compile(r"^/v1/maps/[^/]+(?=/)")


def work_kind(method: str, path: str) -> WorkKind | None:
    """The kind of work a request will do, from its method and path (None: not admitted).
    ``/v1/maps/{map}/...`` routes are the same work as their default-map twins."""
    path = _MAP_PREFIX.sub("/v1", path, count=1)
    if method == "POST" and path in ("/v1/query", "/v1/query/raw"):
        return "query"
    if method == "POST" and path == "/v1/submaps/bulk":
        return "bulk"
    if (method == "POST" and path == "/v1/submaps") or (
        method == "PUT" and path.startswith("/v1/submaps/") and path.count("/") == 3
    ):
        return "ingest"
    return None


class _Waiter:
    __slots__ = ("event", "granted")

    def __init__(self) -> None:
        self.event = anyio.Event()
        self.granted = False


class Pool:
    """``slots`` holders at once, ``queue`` waiters in FIFO order; all on the event loop."""

    def __init__(self, kind: WorkKind, slots: int, queue: int, status: int, metrics) -> None:
        self.kind = kind
        self.slots = slots
        self.queue = queue
        self.status = status
        self.metrics = metrics
        self.running = 0
        self.waiting: deque[_Waiter] = deque()
        self.hold_s: float | None = None  # EWMA of how long a slot is held

    def _gauges(self) -> None:
        if self.metrics is not None:
            self.metrics.admission_running.labels(kind=self.kind).set(self.running)
            self.metrics.admission_queued.labels(kind=self.kind).set(len(self.waiting))

    def retry_after_s(self) -> float:
        """About when a slot frees up: the work ahead times the mean hold, per slot."""
        per = self.hold_s if self.hold_s is not None else 1.0
        return min(120.0, max(1.0, per * (self.running + len(self.waiting)) / self.slots))

    def _shed(self, reason: str, detail: str) -> Overloaded:
        if self.metrics is not None:
            self.metrics.admission_shed.labels(kind=self.kind, reason=reason).inc()
        return Overloaded(detail, retry_after_s=self.retry_after_s(), status=self.status)

    async def acquire(self, timeout_s: float) -> None:
        """Take a slot, wait for one in the queue, or raise ``Overloaded`` (queue full / waited
        too long)."""
        if self.running < self.slots and not self.waiting:
            self.running += 1
            self._gauges()
            return
        if len(self.waiting) >= self.queue:
            raise self._shed(
                "queue_full",
                f"{self.kind} capacity is full ({self.running} running, "
                f"{len(self.waiting)} queued); retry later",
            )
        waiter = _Waiter()
        self.waiting.append(waiter)
        self._gauges()
        try:
            with anyio.move_on_after(timeout_s):
                await waiter.event.wait()
        except BaseException:
            if waiter.granted:  # handed a slot just as this request was cancelled
                self.release()
            else:
                self.waiting.remove(waiter)
                self._gauges()
            raise
        if not waiter.granted:
            self.waiting.remove(waiter)
            self._gauges()
            raise self._shed(
                "queue_timeout", f"waited {timeout_s:g} s for a {self.kind} slot; retry later"
            )

    def release(self, held_s: float | None = None) -> None:
        """Give the slot to the first waiter, or free it."""
        if held_s is not None:
            self.hold_s = (
                held_s if self.hold_s is None else self.hold_s + _EWMA * (held_s - self.hold_s)
            )
        if self.waiting:
            waiter = self.waiting.popleft()
            waiter.granted = True
            waiter.event.set()
        else:
            self.running -= 1
        self._gauges()


class Ticket:
    """One admitted request: its pool slot (reference counted) and its cancel token."""

    def __init__(self, pool: Pool, token: CancelToken) -> None:
        self.pool = pool
        self.kind = pool.kind
        self.token = token
        self._refs = 1  # the request itself; each worker thread adds one while it runs
        self._t0 = time.monotonic()

    def ref(self) -> None:
        self._refs += 1

    def unref(self) -> None:
        self._refs -= 1
        if self._refs == 0:
            self.pool.release(time.monotonic() - self._t0)


class TrackedCall:
    """A call for a worker thread that keeps the ticket's slot until the thread is done.

    If the request gives up before the thread starts (timeout or disconnect while waiting for a
    worker), the call is skipped: abandoned work that has not started never runs.
    """

    def __init__(self, call: Callable[[], T], ticket: Ticket | None, metrics, kind: str) -> None:
        self.call = call
        self.ticket = ticket
        self.metrics = metrics
        self.kind = kind
        self.loop = asyncio.get_running_loop()
        self.state = "pending"  # -> running -> done, or -> skipped
        self.lock = threading.Lock()
        if ticket is not None:
            ticket.ref()

    def __call__(self):
        with self.lock:
            skipped = self.state == "skipped"
            self.state = "done" if skipped else "running"
        if skipped:
            reason = (self.ticket.token.reason if self.ticket else None) or "timeout"
            exc = Cancelled("abandoned before it started", reason=reason, stage="decode", done=())
            self._count(exc)
            raise exc
        try:
            return self.call()
        except Cancelled as exc:
            self._count(exc)
            raise
        finally:
            with self.lock:
                self.state = "done"
            if self.ticket is not None:
                # RuntimeError: the loop is gone (shutdown), nothing is left to release
                with contextlib.suppress(RuntimeError):
                    self.loop.call_soon_threadsafe(self.ticket.unref)

    def _count(self, exc: Cancelled) -> None:
        if self.metrics is not None:
            self.metrics.work_cancelled.labels(
                kind=self.kind, reason=exc.reason, stage=exc.stage
            ).inc()

    def give_up(self) -> None:
        """On the loop, when the awaiting request stops waiting for the thread."""
        with self.lock:
            skipped = self.state == "pending"
            if skipped:
                self.state = "skipped"
        if skipped and self.ticket is not None:
            self.ticket.unref()


def _lower_priority(nice: int) -> None:
    """Worker-thread initializer: raise this thread's nice value (Linux: per thread)."""
    if nice <= 0 or not hasattr(os, "setpriority"):
        return
    try:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + nice))
    except OSError as exc:  # not allowed here: bulk ingest then competes at normal priority
        log.warning("could not lower the bulk ingest thread's priority: %s", exc)


class AdmissionController:
    """The pools of one app (made in its lifespan) and bulk ingest's low-priority thread."""

    def __init__(self, api, metrics=None) -> None:
        self.request_timeout_s = api.request_timeout_s
        self.queue_timeout_s = api.queue_timeout_s
        self.bulk_nice = api.bulk_nice
        self.metrics = metrics
        self.pools: dict[str, Pool] = {
            "query": Pool("query", api.worker_threads, api.query_queue, 503, metrics),
            "ingest": Pool("ingest", api.ingest_slots, api.ingest_queue, 503, metrics),
            # one bulk load at a time is a usage limit, hence 429 rather than 503
            "bulk": Pool("bulk", api.bulk_slots, api.bulk_queue, 429, metrics),
        }
        self.bulk_executor = ThreadPoolExecutor(
            max_workers=api.bulk_slots,
            thread_name_prefix="pcan-bulk",
            initializer=_lower_priority,
            initargs=(self.bulk_nice,),
        )
        if metrics is not None:  # every series from the closed label sets, present from the start
            for kind in WORK_KINDS:
                self.pools[kind]._gauges()
                for reason in SHED_REASONS:
                    metrics.admission_shed.labels(kind=kind, reason=reason)
                for reason in CANCEL_REASONS:
                    for stage in STAGES:
                        metrics.work_cancelled.labels(kind=kind, reason=reason, stage=stage)
            for reason in SLOW_CLIENT_REASONS:
                metrics.slow_clients.labels(reason=reason)

    async def admit(self, kind: WorkKind) -> Ticket:
        """A ticket for one request of ``kind``, or ``Overloaded``."""
        arrived = time.monotonic()
        pool = self.pools[kind]
        # no point waiting for a slot past the request's own deadline
        await pool.acquire(min(self.queue_timeout_s, self.request_timeout_s))
        # The deadline counts from arrival: time spent queued is time the client waited.
        return Ticket(pool, CancelToken(arrived + self.request_timeout_s))

    def close(self) -> None:
        """Wait for a running bulk ingest to commit (called from the lifespan's end)."""
        self.bulk_executor.shutdown(wait=True)


# --- ASGI -----------------------------------------------------------------------------------------
def _problem(status: int, type_: str, title: str, detail: str, scope: Scope) -> bytes:
    return problem_bytes(status, type_, title, detail, scope.get("state", {}).get("request_id"))


class AdmissionMiddleware:
    """Admit or shed requests that do CPU work before their body is read.

    The controller lives on ``app.state.admission`` (made in the lifespan); without it every
    request passes (an app used without its lifespan).
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        kind = None
        if scope["type"] == "http":
            kind = work_kind(scope.get("method", ""), scope.get("path", ""))
        app = scope.get("app")
        controller = getattr(getattr(app, "state", None), "admission", None) if kind else None
        if controller is None:
            await self.app(scope, receive, send)
            return
        try:
            ticket = await controller.admit(kind)
        except Overloaded as exc:
            body = _problem(exc.status, exc.type, exc.title, exc.detail, scope)
            retry = str(max(1, math.ceil(exc.retry_after_s))).encode()
            # the body was never read and nothing ran: a create may be sent again (the client
            # retries non-idempotent requests on this header only)
            extra = [(b"retry-after", retry), (UNPROCESSED_HEADER.encode(), b"true")]
            await send_problem(send, exc.status, body, extra)
            return
        scope.setdefault("state", {})["admission"] = ticket
        try:
            await self.app(scope, receive, send)
        finally:
            ticket.unref()


class _BodyTimeoutError(Exception):
    pass


class BodyTimeoutMiddleware:
    """408 and close when the client is slower than ``timeout_s`` to send the next body chunk."""

    def __init__(self, app: ASGIApp, timeout_s: float, metrics=None) -> None:
        self.app = app
        self.timeout_s = timeout_s
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        complete = False
        timed_out = False
        started = False

        async def timed_receive() -> Message:
            nonlocal complete, timed_out
            if complete:  # after the body only a disconnect can come: wait for it freely
                return await receive()
            with anyio.move_on_after(self.timeout_s) as waited:
                message = await receive()
            if waited.cancelled_caught:
                timed_out = True
                raise _BodyTimeoutError()
            if message["type"] != "http.request" or not message.get("more_body", False):
                complete = True
            return message

        async def guarded_send(message: Message) -> None:
            nonlocal started
            if timed_out:
                return  # the app's answer to a cut-off body is replaced by the 408
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, timed_receive, guarded_send)
        except _BodyTimeoutError:
            pass
        except Exception:
            if not timed_out:
                raise
        if timed_out and not started:
            if self.metrics is not None:
                self.metrics.slow_clients.labels(reason="body_timeout").inc()
            detail = f"no request body data for {self.timeout_s:g} s"
            body = _problem(408, "request-timeout", "Request body timed out", detail, scope)
            await send_problem(send, 408, body, [(b"connection", b"close")])
