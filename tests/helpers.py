"""Helpers shared by the test suites: settings for a test app, benchmark-style clouds, hostile
metadata. ``tests/api/apihelpers.py`` and ``tests/reliability/relhelpers.py`` re-export them with
their suite's keys (``tests/conftest.py`` puts this folder on ``sys.path``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from hypothesis import strategies as st
from pydantic import SecretStr

from service.paths import OXFORD_DH3D
from service.pointcloud.formats import to_bytes
from service.settings import DEMO_MODEL, Settings

OXFORD = OXFORD_DH3D


def make_settings(
    model: Path, data_dir: Path, *, write_key: str, read_key: str | None = None, **api
) -> Settings:
    """Settings for a test app: the model, one thread, a write key, a read key or none, and
    ``api`` overrides (``max_body_bytes=...``)."""
    s = Settings()
    s.model.path = model
    s.model.threads = 1
    # not the default auto, whose first start measures every engine (tests/model tests that)
    s.model.engine = "onnxruntime"
    s.index.data_dir = data_dir
    s.auth.write_keys = [SecretStr(write_key)]
    s.auth.read_keys = [SecretStr(read_key)] if read_key else []
    # The suites send wrong keys by the thousand on purpose; test_hardening tests the limiter.
    s.auth.max_failures = 1_000_000
    if Path(model).resolve() != DEMO_MODEL.resolve():
        # the tiny test model's untrained descriptors lie far apart: no out-of-distribution
        # gate for it (the shipped model's gate comes from its confidence.json)
        s.verify.max_descriptor_distance = 2.0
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


# --- hostile metadata (one write must never break later reads) ---------------------
HOSTILE_TAGS = {
    "lone surrogate": '{"a": "\\ud800"}',
    "lone low surrogate key": '{"\\udfff": "v"}',
    "nested 1000 deep": '{"a": ' + "{" * 1000 + "}" * 1000 + "}",
    "list nested 100k deep": "[" * 100_000 + "]" * 100_000,
    "object nested 50k deep": '{"a":' * 50_000 + "1" + "}" * 50_000,
    "huge integer": '{"a": ' + "9" * 5000 + "}",
    "NUL in value": '{"a": "x\\u0000y"}',
    "escape in key": '{"\\u001b[31m": "red"}',
    "newline in value": '{"a": "line\\nbreak"}',
    "non-string value": '{"a": 1}',
    "nested value": '{"a": {"b": "c"}}',
    "list": '["a"]',
    "empty key": '{"": "v"}',
    "long key": json.dumps({"k" * 129: "v"}),
    "long value": json.dumps({"k": "v" * 1025}),
    "65 tags": json.dumps({f"k{i}": "v" for i in range(65)}),
    "over the byte limit": json.dumps({"k": "v"}) + " " * 300_000,
    "not json": "{a: b}",
}


# Any code point, surrogates and controls included; keys and values of any length near the limits.
ANY_CHAR = st.characters(min_codepoint=0, max_codepoint=0x10FFFF, exclude_categories=())
TEXT = st.text(ANY_CHAR, max_size=40) | st.text(st.sampled_from("ab\ud800\x00 é"), max_size=4)
TAGS = st.dictionaries(TEXT, TEXT, max_size=6) | st.dictionaries(
    TEXT, st.recursive(TEXT, lambda c: st.lists(c) | st.dictionaries(TEXT, c), max_leaves=5)
)


# What the fuzzers send as the ``tags`` form field: the red team's shapes and generated objects.
TAGS_FIELD = st.sampled_from(list(HOSTILE_TAGS.values())) | st.builds(json.dumps, TAGS)
