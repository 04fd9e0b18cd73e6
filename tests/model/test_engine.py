"""Tests of the ONNX Runtime engine (service/model/engine.py) on a tiny exported PCAN."""

from __future__ import annotations

import json
import shutil
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import torch

from model_export.export import synthetic_clouds
from model_export.network_embed import embed_clouds
from service.errors import InvalidInput, ManifestError
from service.model.engine import Engine
from service.model.manifest import load_manifest, sha256_file

TINY_N = 1024  # tests/model/conftest.py

torch.set_num_threads(2)


@pytest.fixture(scope="module")
def engine(tiny_onnx: Path) -> Engine:
    """One engine over the tiny model, shared by the module."""
    return Engine(tiny_onnx, threads=2, max_batch=8)


@pytest.fixture(scope="module")
def clouds() -> np.ndarray:
    """Eight synthetic clouds the model has not seen."""
    return synthetic_clouds(8, TINY_N, seed=42)


def test_embed_matches_torch(engine: Engine, tiny_torch, clouds: np.ndarray) -> None:
    res = engine.embed(clouds)
    desc, att = embed_clouds(tiny_torch, clouds)
    assert res.descriptors.shape == (8, 256) and res.attention.shape == (8, TINY_N)
    assert res.descriptors.dtype == np.float32
    np.testing.assert_allclose(res.descriptors, desc, atol=1e-4)
    np.testing.assert_allclose(res.attention, att, atol=1e-4)
    cos = (res.descriptors * desc).sum(axis=1)
    assert cos.min() >= 0.9999
    assert res.attention.std(axis=1).min() > 1e-3, "attention is constant: parity would be trivial"
    np.testing.assert_allclose(np.linalg.norm(res.descriptors, axis=1), 1.0, atol=1e-5)
    assert set(res.timings_ms) == {"grouping", "model"}


def test_batch_one_equals_batch_eight(engine: Engine, clouds: np.ndarray) -> None:
    batched = engine.embed(clouds)
    for i in (0, 5):
        one = engine.embed(clouds[i : i + 1])
        np.testing.assert_allclose(one.descriptors[0], batched.descriptors[i], atol=1e-5)
        np.testing.assert_allclose(one.attention[0], batched.attention[i], atol=1e-5)


def test_chunks_beyond_max_batch(tiny_onnx: Path, clouds: np.ndarray) -> None:
    small = Engine(tiny_onnx, threads=1, max_batch=3, warmup=False)
    res = small.embed(clouds[:5])
    assert res.descriptors.shape == (5, 256)


def test_concurrent_embeds_are_identical(engine: Engine, clouds: np.ndarray) -> None:
    ref = engine.embed(clouds[:2]).descriptors
    with ThreadPoolExecutor(4) as pool:
        outs = list(pool.map(lambda _: engine.embed(clouds[:2]).descriptors, range(8)))
    for out in outs:
        np.testing.assert_array_equal(out, ref)


@pytest.mark.parametrize(
    "shape", [(TINY_N, 3), (1, TINY_N - 1, 3), (2, TINY_N, 4), (1, 4096, 3)], ids=str
)
def test_wrong_input_shape_is_invalid_input(engine: Engine, shape: tuple[int, ...]) -> None:
    with pytest.raises(InvalidInput):
        engine.embed(np.zeros(shape, np.float32))


def _copy(tiny_onnx: Path, tmp_path: Path) -> tuple[Path, dict]:
    """A private copy of the model folder and its manifest as a dict."""
    for name in ("model.onnx", "manifest.json"):
        shutil.copyfile(tiny_onnx.parent / name, tmp_path / name)
    return tmp_path / "model.onnx", json.loads((tmp_path / "manifest.json").read_text())


def _tamper_name(m: dict) -> None:
    m["inputs"][1]["name"] = "centroids"


def _tamper_dtype(m: dict) -> None:
    m["inputs"][0]["dtype"] = "float16"


def _tamper_shape(m: dict) -> None:
    m["outputs"][0]["shape"] = ["batch", 128]


def _tamper_sha(m: dict) -> None:
    m["sha256"] = "0" * 64


def _tamper_json(m: dict) -> None:
    m.pop("inputs")


@pytest.mark.parametrize(
    "tamper", [_tamper_name, _tamper_dtype, _tamper_shape, _tamper_sha, _tamper_json]
)
def test_tampered_manifest_is_refused(tiny_onnx: Path, tmp_path: Path, tamper) -> None:
    model, manifest = _copy(tiny_onnx, tmp_path)
    tamper(manifest)
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ManifestError):
        Engine(model, warmup=False)


def test_changed_model_bytes_are_refused(tiny_onnx: Path, tmp_path: Path) -> None:
    model, _ = _copy(tiny_onnx, tmp_path)
    with open(model, "ab") as f:
        f.write(b"\0")
    with pytest.raises(ManifestError, match="sha256"):
        Engine(model, warmup=False)


def test_missing_manifest_or_model_is_refused(tiny_onnx: Path, tmp_path: Path) -> None:
    shutil.copyfile(tiny_onnx, tmp_path / "model.onnx")
    with pytest.raises(ManifestError):
        Engine(tmp_path / "model.onnx", warmup=False)
    with pytest.raises(ManifestError):
        Engine(tmp_path / "absent.onnx", warmup=False)


def test_manifest_identity(tiny_onnx: Path) -> None:
    m = load_manifest(tiny_onnx)
    assert m.sha256 == sha256_file(tiny_onnx)
    assert [s.name for s in m.inputs][:2] == ["points", "centroid_idx"]
    assert m.inputs[0].shape == ["batch", TINY_N, 3]
    assert m.parity["passed"] is True
