"""An app that has shut down is freed, with its model and index (the test suite creates hundreds:
each one kept alive held ~110 MB, and the suite grew past 10 GB)."""

from __future__ import annotations

import gc
import weakref

from fastapi.testclient import TestClient

from helpers import make_settings
from service.api.app import create_app
from service.settings import DEMO_MODEL


def test_a_shut_down_app_and_its_pipeline_are_garbage(tmp_path):
    def serve_once():
        app = create_app(make_settings(DEMO_MODEL, tmp_path / "data", write_key="w"))
        with TestClient(app) as client:
            assert client.get("/readyz").status_code == 200
            assert client.get("/docs").status_code == 200  # the docs' handlers exist
            pipeline = app.state.pipeline
        return weakref.ref(app), weakref.ref(pipeline), weakref.ref(pipeline.engine)

    refs = serve_once()
    gc.collect()
    assert [r() is None for r in refs] == [True, True, True]
