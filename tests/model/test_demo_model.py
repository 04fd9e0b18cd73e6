"""The committed demo model: identity, size, provenance, and the answers it gives on the demo."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from service.demo import DEMO_DIR, DEMO_MAP
from service.model.engine import Engine
from service.model.manifest import load_manifest, sha256_file
from service.paths import OXFORD_DH3D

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


def test_manifest_data_command_names_the_town_it_was_trained_on() -> None:
    """The recorded `pcan synth` size still builds the 2.6 km town the demo model saw."""
    from model_export.synth.generate import SIZES
    from model_export.synth.world import TownParams

    cmd = load_manifest(MODEL).training["data"].split()
    size = cmd[cmd.index("--size") + 1]
    assert size == "compact" and cmd[cmd.index("--seed") + 1] == "1"
    assert SIZES[size].town == TownParams(width_m=560.0, height_m=480.0, n_prototypes=8)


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


OXFORD = OXFORD_DH3D


@pytest.mark.skipif(not OXFORD.is_dir(), reason="shared Oxford RobotCar data not present")
def test_real_oxford_other_traversal_finds_the_same_place() -> None:
    """Map: run 2015-03-10 raw submaps; queries: run 2015-11-13 with a true place < 25 m."""
    import csv

    from service.pointcloud.formats import read_path
    from service.pointcloud.preprocess import PreprocessParams, preprocess

    with open(OXFORD / "locations.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    engine = Engine(MODEL, threads=2)
    params = PreprocessParams(crop_radius_m=25.0)

    def embed(rs):
        clouds = [
            preprocess(read_path(OXFORD / r["file"], "xyz32-bin").xyz, params).points for r in rs
        ]
        return engine.embed(np.stack(clouds)).descriptors

    a = [r for r in rows if r["run"] == "2015-03-10-14-18-10"]
    b = [r for r in rows if r["run"] == "2015-11-13-10-28-08"]
    da, db = embed(a), embed(b)
    xya = np.array([(float(r["northing"]), float(r["easting"])) for r in a])
    hits1 = hits5 = n = 0
    for r, d in zip(b, db, strict=True):
        true = np.hypot(xya[:, 0] - float(r["northing"]), xya[:, 1] - float(r["easting"])) < 25
        if not true.any():
            continue
        n += 1
        order = np.argsort(np.linalg.norm(da - d, axis=1), kind="stable")
        hits1 += bool(true[order[0]])
        hits5 += bool(true[order[:5]].any())
    # measured with this model: 24 queries, 20 first (0.833), 22 in the top 5 (0.917); the
    # models shipped before it: 19 / 22 and 18 / 21; chance@1 ~0.06. One query of slack for int8
    # across CPUs.
    assert n == 24
    assert hits1 >= 19 and hits5 >= 21
