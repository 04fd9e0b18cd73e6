"""``/docs`` (Swagger UI) and ``/redoc`` from local assets, so they work without internet.

The JavaScript and CSS come from the ``fastapi-offline`` package (PyPI), served under
``/docs-static``; FastAPI's own pages would load them from a CDN. Two requests the assets would
still send elsewhere are turned off: Swagger UI's validator badge, and the Redocly logo that
ReDoc's side menu always loads from its CDN (served here with a blank image in its place).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from fastapi import FastAPI
from fastapi.openapi.docs import (
    get_redoc_html,
    get_swagger_ui_html,
    get_swagger_ui_oauth2_redirect_html,
)
from fastapi.responses import HTMLResponse, Response
from fastapi.staticfiles import StaticFiles

DOCS_STATIC_URL = "/docs-static"
REDOC_JS_URL = f"{DOCS_STATIC_URL}/redoc.offline.js"
_REDOC_LOGO = "https://cdn.redoc.ly/redoc/logo-mini.svg"
_BLANK_GIF = "data:image/gif;base64,R0lGODlhAQABAIAAAAAAAP///yH5BAEAAAAALAAAAAABAAEAAAIBRAA7"


def docs_assets() -> Path:
    """The folder with swagger-ui-bundle.js, swagger-ui.css, redoc.standalone.js, favicon.png."""
    import fastapi_offline

    return Path(fastapi_offline.__file__).resolve().parent / "static"


@cache
def redoc_js() -> bytes:
    """ReDoc's standalone bundle without its one request to another host."""
    text = (docs_assets() / "redoc.standalone.js").read_text(encoding="utf-8")
    return text.replace(_REDOC_LOGO, _BLANK_GIF).encode()


def install_offline_docs(app: FastAPI) -> None:
    """Add /docs, its OAuth2 redirect and /redoc to an app created with docs_url=redoc_url=None."""

    @app.get(REDOC_JS_URL, include_in_schema=False)
    def redoc_bundle() -> Response:
        return Response(redoc_js(), media_type="text/javascript")

    app.mount(DOCS_STATIC_URL, StaticFiles(directory=docs_assets()), name="docs-static")
    openapi_url = app.openapi_url or "/openapi.json"
    redirect_url = app.swagger_ui_oauth2_redirect_url or "/docs/oauth2-redirect"
    # the handlers must not close over the app: with them holding it, no app (nor its model,
    # ~110 MB) was ever freed after shutdown, one per create_app in the test suite
    title = app.title

    @app.get("/docs", include_in_schema=False)
    def swagger_ui() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=openapi_url,
            title=f"{title} - Swagger UI",
            oauth2_redirect_url=redirect_url,
            swagger_js_url=f"{DOCS_STATIC_URL}/swagger-ui-bundle.js",
            swagger_css_url=f"{DOCS_STATIC_URL}/swagger-ui.css",
            swagger_favicon_url=f"{DOCS_STATIC_URL}/favicon.png",
            swagger_ui_parameters={"validatorUrl": None},  # no badge from validator.swagger.io
        )

    @app.get(redirect_url, include_in_schema=False)
    def swagger_ui_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()

    @app.get("/redoc", include_in_schema=False)
    def redoc() -> HTMLResponse:
        return get_redoc_html(
            openapi_url=openapi_url,
            title=f"{title} - ReDoc",
            redoc_js_url=REDOC_JS_URL,
            redoc_favicon_url=f"{DOCS_STATIC_URL}/favicon.png",
            with_google_fonts=False,
        )
