"""Fixtures for the HTTP API: a real exported (tiny) ONNX model, real faiss, real SQLite."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from apihelpers import make_settings
from fastapi.testclient import TestClient

from service.api.app import create_app
from service.settings import Settings


@pytest.fixture
def settings(tiny_model: Path, tmp_path: Path) -> Settings:
    return make_settings(tiny_model, tmp_path / "data")


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    with TestClient(create_app(settings)) as c:
        yield c
