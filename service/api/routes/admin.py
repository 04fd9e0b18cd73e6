"""Admin routes: online model rollout (``service/rollout.py``); an admin key only.

``POST /v1/admin/reindex`` loads a model file on the server beside the serving one and re-embeds
every stored cloud into a new index generation in the background; queries keep being answered
by the old model until the atomic switch. ``GET /v1/admin/reindex`` (and ``/v1/info``'s
``rollout``) shows the progress; ``DELETE /v1/admin/reindex`` aborts it. On a PostgreSQL
catalog shared by replicas the replica asked leads and every replica switches with it.
"""

from __future__ import annotations

import threading

import anyio
from fastapi import APIRouter, Request, Response
from pydantic import BaseModel, ConfigDict, Field

from service.api.deps import AdminAuth, get_pipeline
from service.api.errors import Problem

router = APIRouter(prefix="/v1/admin", tags=["admin"])
_AUTH = {
    401: {"model": Problem, "description": "Missing or unknown API key."},
    403: {"model": Problem, "description": "Not an admin key, or no admin keys configured."},
    503: {"model": Problem, "description": "Not loaded yet."},
}
_create_lock = threading.Lock()


class ReindexRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    model_path: str = Field(
        min_length=1,
        max_length=4096,
        description="The new ONNX model on the server's file system (manifest.json beside it).",
    )
    sha256: str | None = Field(
        None,
        pattern=r"^[0-9a-f]{64}$",
        description="The sha256 the model must have (its manifest's); refused (422) otherwise.",
    )


class RolloutState(BaseModel):
    state: str = Field(
        description="idle, embedding, catching-up, switching, done or failed; on a follower "
        "replica also following (another replica leads)."
    )
    model_path: str | None = None
    from_sha: str | None = None
    to_sha: str | None = None
    total: int = Field(0, description="Submaps to re-embed (at the start).")
    done: int = Field(0, description="Of them re-embedded so far.")
    replayed: int = Field(0, description="Change-log entries replayed into the new generation.")
    started_at: float | None = None
    finished_at: float | None = None
    error: str | None = None
    role: str | None = Field(
        None,
        description="Across replicas (PostgreSQL catalog): leader (re-embeds and switches "
        "the catalog) or follower (switches when the catalog says so); null on one process.",
    )


def get_rollout(request: Request):
    """The app's rollout controller (made on first use, for the loaded pipeline)."""
    from service.factory import get_rollout as make

    state = request.app.state
    pipeline = get_pipeline(request)
    with _create_lock:
        if getattr(state, "rollout", None) is None:
            state.rollout = make(state.settings, pipeline)
        return state.rollout


def rollout_status(app) -> dict | None:
    """The rollout block of ``/v1/info`` (None before any rollout)."""
    rollout = getattr(app.state, "rollout", None)
    return None if rollout is None else rollout.status()


@router.post(
    "/reindex",
    operation_id="start_reindex",
    status_code=202,
    response_model=RolloutState,
    responses={
        **_AUTH,
        400: {"model": Problem, "description": "The JSON body cannot be parsed."},
        409: {
            "model": Problem,
            "description": "A rollout is running, the model is the one serving already, or "
            "some submaps have no stored cloud to re-embed.",
        },
        422: {
            "model": Problem,
            "description": "No such model file, an unloadable model, another sha256, another "
            "descriptor size or preprocessing.",
        },
    },
    dependencies=[AdminAuth],
    summary="Roll out a new model online: re-embed into a new generation, then switch",
)
async def start_reindex(request: Request, body: ReindexRequest, response: Response) -> RolloutState:
    """202 once the new model is loaded and checked; the rebuild runs in the background."""
    rollout = get_rollout(request)
    status = await anyio.to_thread.run_sync(
        lambda: rollout.start(body.model_path, expect_sha=body.sha256)
    )
    response.headers["Location"] = "/v1/admin/reindex"
    return RolloutState(**status)


@router.get(
    "/reindex",
    operation_id="reindex_status",
    response_model=RolloutState,
    responses=_AUTH,
    dependencies=[AdminAuth],
    summary="Progress of the current or last online rollout",
)
def reindex_status(request: Request) -> RolloutState:
    return RolloutState(**get_rollout(request).status())


@router.delete(
    "/reindex",
    operation_id="abort_reindex",
    response_model=RolloutState,
    responses={
        **_AUTH,
        409: {
            "model": Problem,
            "description": "No rollout is running (or pending on the shared catalog), or it "
            "switched already.",
        },
    },
    dependencies=[AdminAuth],
    summary="Abort the running online rollout (across replicas: the one pending on the catalog)",
)
async def abort_reindex(request: Request) -> RolloutState:
    """The old model keeps serving everywhere; the staged work is dropped."""
    rollout = get_rollout(request)
    return RolloutState(**await anyio.to_thread.run_sync(rollout.abort))
