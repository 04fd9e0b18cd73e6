"""Dependencies: the app's state and API-key authorisation."""

from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, HTTPException, Request
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer

from service.errors import NotReady
from service.pipeline import Pipeline
from service.settings import Settings

_bearer = HTTPBearer(auto_error=False, description="API key as a Bearer token.")
_api_key = APIKeyHeader(name="X-API-Key", auto_error=False, description="API key header.")


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_pipeline(request: Request) -> Pipeline:
    pipeline = getattr(request.app.state, "pipeline", None)
    if pipeline is None:
        raise NotReady(getattr(request.app.state, "not_ready_reason", "still starting"))
    return pipeline


def _presented_key(
    bearer: HTTPAuthorizationCredentials | None, header_key: str | None
) -> str | None:
    if header_key:
        return header_key
    if bearer is not None and bearer.credentials:
        return bearer.credentials
    return None


def _matches(key: str, candidates) -> bool:
    # Compare against every candidate (no early exit) in constant time per key.
    found = False
    encoded = key.encode()
    for c in candidates:
        found |= hmac.compare_digest(encoded, c.get_secret_value().encode())
    return found


_WWW = {"WWW-Authenticate": 'Bearer realm="pcan"'}


def check_key(auth, key: str | None, *, write: bool, admin: bool = False) -> tuple[int, str] | None:
    """None when ``key`` may use a read (write=False), write or admin route, else
    (status, detail). Admin keys open the admin routes only; no other key opens them."""
    if admin:
        if key is None:
            return 401, "this route needs an admin API key (Authorization: Bearer or X-API-Key)"
        if _matches(key, auth.admin_keys):
            return None
        if _matches(key, auth.write_keys) or _matches(key, auth.read_keys):
            return 403, "this API key may not use the admin routes"
        if not auth.admin_keys:
            return (
                403,
                "admin routes are disabled: no admin keys configured (PCAN_AUTH__ADMIN_KEYS)",
            )
        return 401, "unknown API key"
    if not write:
        if not auth.read_keys:
            return None
        if key is None:
            return 401, "this route needs an API key (Authorization: Bearer or X-API-Key)"
        if _matches(key, auth.read_keys) or _matches(key, auth.write_keys):
            return None
        if _matches(key, auth.admin_keys):
            return 403, "an admin API key opens the admin routes only"
        return 401, "unknown API key"
    if key is None:
        return 401, "this route needs a write API key (Authorization: Bearer or X-API-Key)"
    if _matches(key, auth.write_keys):
        return None
    if _matches(key, auth.read_keys):
        return 403, "this API key may query but not change the map"
    if _matches(key, auth.admin_keys):
        return 403, "an admin API key opens the admin routes only"
    if not auth.write_keys:
        return 403, "map writes are disabled: no write keys configured (PCAN_AUTH__WRITE_KEYS)"
    return 401, "unknown API key"


def require_read(
    request: Request,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
    header_key: Annotated[str | None, Depends(_api_key)],
) -> None:
    """Queries: open when no read key is configured, else a read or write key."""
    denied = check_key(
        request.app.state.settings.auth, _presented_key(bearer, header_key), write=False
    )
    if denied:
        raise HTTPException(denied[0], denied[1], _WWW if denied[0] == 401 else None)


def require_write(
    request: Request,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
    header_key: Annotated[str | None, Depends(_api_key)],
) -> None:
    """Map changes: always need a write key; without any configured, writes are disabled."""
    denied = check_key(
        request.app.state.settings.auth, _presented_key(bearer, header_key), write=True
    )
    if denied:
        raise HTTPException(denied[0], denied[1], _WWW if denied[0] == 401 else None)


def require_admin(
    request: Request,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
    header_key: Annotated[str | None, Depends(_api_key)],
) -> None:
    """Admin routes (model rollout): an admin key; without any configured, they are disabled."""
    denied = check_key(
        request.app.state.settings.auth,
        _presented_key(bearer, header_key),
        write=True,
        admin=True,
    )
    if denied:
        raise HTTPException(denied[0], denied[1], _WWW if denied[0] == 401 else None)


PipelineDep = Annotated[Pipeline, Depends(get_pipeline)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
ReadAuth = Depends(require_read)
WriteAuth = Depends(require_write)
AdminAuth = Depends(require_admin)
