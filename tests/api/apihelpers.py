"""Shared helpers of the API tests (imported by conftest and the tests)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydantic import SecretStr

from service.paths import OXFORD_DH3D
from service.pointcloud.formats import to_bytes
from service.settings import Settings

OXFORD = OXFORD_DH3D
WRITE_KEY = "test-write-key"
READ_KEY = "test-read-key"
W = {"X-API-Key": WRITE_KEY}


def make_settings(model: Path, data_dir: Path, **api) -> Settings:
    """Settings for a test app: tiny model, one thread, a write key, no read keys."""
    s = Settings()
    s.model.path = model
    s.model.threads = 1
    s.index.data_dir = data_dir
    s.auth.write_keys = [SecretStr(WRITE_KEY)]
    s.auth.read_keys = []
    s.auth.max_failures = 1_000_000  # suites send wrong keys on purpose (limiter: test_hardening)
    for k, v in api.items():
        setattr(s.api, k, v)
    return s


def prepared_cloud(seed: int) -> np.ndarray:
    """A benchmark-style submap: 4096 points in [-1, 1]^3 with some structure."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-0.7, 0.7, size=(12, 3))
    pts = centres[rng.integers(0, 12, 4096)] + rng.normal(0, 0.08, size=(4096, 3))
    return np.clip(pts, -1, 1).astype(np.float32)


def pnv_bytes(seed: int) -> bytes:
    """A prepared submap as PointNetVLAD .bin bytes."""
    return to_bytes(prepared_cloud(seed), "pnv-bin")
