"""The committed demo model: identity, size, provenance, and the answers it gives on the demo."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from service.demo import DEMO_DIR, DEMO_MAP
from service.model.engine import Engine
from service.model.manifest import load_manifest, sha256_file

MODEL = DEMO_DIR / "model.onnx"
pytestmark = pytest.mark.skipif(not MODEL.is_file(), reason="no demo model committed yet")


def test_manifest_identity_size_and_provenance() -> None:
    manifest = load_manifest(MODEL)  # raises when the sha differs
    assert manifest.sha256 == sha256_file(MODEL)
    assert MODEL.stat().st_size < 25 * 1024 * 1024
    assert manifest.variant == "pcan" and manifest.descriptor_dim == 256
    assert manifest.training.get("command") and manifest.training.get("git_sha")
    ev = manifest.evaluation
    assert {"ar@1", "ar@1%"} <= set(ev) and 0 < ev["ar@1%"] <= 100


def test_examples_give_the_recorded_descriptors_and_matches() -> None:
    check = json.loads((DEMO_DIR / "check.json").read_text())
    engine = Engine(MODEL, threads=1)
    assert check["model_sha256"] == engine.sha
    with np.load(DEMO_MAP) as z:
        ids, clouds = z["ids"], z["clouds"].astype(np.float32)
    db = np.concatenate(
        [engine.embed(clouds[i : i + 16]).descriptors for i in range(0, len(clouds), 16)]
    )
    assert check["examples"]
    for name, want in check["examples"].items():
        q = np.fromfile(DEMO_DIR / "examples" / name, dtype=np.float64).reshape(-1, 3)
        got = engine.embed(q.astype(np.float32)[None]).descriptors[0]
        np.testing.assert_allclose(got, np.array(want["descriptor"]), atol=1e-4)
        order = np.argsort(np.linalg.norm(db - got, axis=1), kind="stable")[: check["top_k"]]
        assert [str(ids[i]) for i in order] == want["top_ids"]


def test_demo_examples_readme_lists_every_example() -> None:
    text = (DEMO_DIR / "examples" / "README.md").read_text()
    for path in Path(DEMO_DIR / "examples").glob("*.bin"):
        assert path.name in text
