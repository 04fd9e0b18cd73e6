"""The web page (``/``, ``/ui``): map and query views, the page's settings, the example clouds.

The page is a static bundle (``service/api/static/ui``, built from ``web/`` by ``make web``) that
calls the public API like any client, with the key the user types (kept in the tab only). These
routes are open and outside the OpenAPI document: they hold no map data.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse

from service.errors import NotFound

STATIC_DIR = Path(__file__).resolve().parents[1] / "static"
UI_DIR = STATIC_DIR / "ui"
UI_STATIC_URL = "/ui/static"

# The page loads only its own files and talks only to this service.
PAGE_HEADERS = {
    "Content-Security-Policy": "default-src 'self'; img-src 'self' data: blob:; "
    "style-src 'self'; script-src 'self'; connect-src 'self'; worker-src 'self' blob:; "
    "object-src 'none'; base-uri 'none'; frame-ancestors 'none'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-cache",
}

router = APIRouter(include_in_schema=False)


@router.get("/", response_class=HTMLResponse)
@router.get("/ui", response_class=HTMLResponse)
def page() -> HTMLResponse:
    """The single-page app."""
    return HTMLResponse((UI_DIR / "index.html").read_text(), headers=PAGE_HEADERS)


@router.get("/ui/config.json")
def config(request: Request) -> JSONResponse:
    """What the page needs before its first API call: whether reads need a key, the formats,
    the example clouds."""
    from service.demo import query_examples
    from service.pointcloud.formats import FORMATS

    settings = request.app.state.settings
    examples = [
        {
            "name": e.name,
            "group": e.group,
            "map": e.map,
            "format": e.format,
            "northing": e.northing,
            "easting": e.easting,
            "url": f"/ui/examples/{e.name}",
        }
        for e in query_examples()
    ]
    return JSONResponse(
        {
            "read_key_required": bool(settings.auth.read_keys),
            "default_map": settings.api.default_map,
            "formats": list(FORMATS),
            "max_top_k": settings.api.max_top_k,
            "examples": examples,
        },
        headers={"Cache-Control": "no-cache"},
    )


@router.get("/ui/examples/{name:path}")
def example(name: str) -> FileResponse:
    """One example cloud's bytes; only names ``/ui/config.json`` lists are served."""
    from service.demo import query_examples

    for e in query_examples():
        if e.name == name:
            return FileResponse(e.path, media_type="application/octet-stream")
    raise NotFound(f"no example named {name!r}", field="name")
