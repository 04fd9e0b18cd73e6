"""The compiled-model cache: one folder per model sha + engine + precision + CPU, never reused
across keys, and a broken entry costs a compile, never the start-up."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from service.model import compiled_cache
from service.model.engine import Engine, openvino_precisions

needs_openvino = pytest.mark.skipif(not openvino_precisions(), reason="openvino not installed")


def _ov(model: Path, cache: Path | None) -> Engine:
    return Engine(model, threads=1, engine="openvino", precision="fp32", cache_dir=cache)


def _cache(e: Engine) -> dict:
    [cand] = e.candidates
    return cand.cache


def _descs(e: Engine) -> np.ndarray:
    pts = np.random.default_rng(3).uniform(-0.5, 0.5, size=(2, e.num_points, 3))
    return e.embed(pts.astype(np.float32)).descriptors


def test_every_part_of_the_key_names_its_own_folder() -> None:
    key = compiled_cache.CacheKey("ab" * 32, "openvino", "2026.5", "fp32", "cpu|avx2 fma")
    names = {key.folder_name()}
    for change in (
        {"model_sha256": "cd" * 32},
        {"engine_version": "2026.6"},
        {"precision": "bf16"},
        {"cpu": "cpu|avx2 avx512f fma"},
        {"cpu": "other cpu|avx2 fma"},
    ):
        names.add(replace(key, **change).folder_name())
    assert len(names) == 6
    assert key.folder_name().startswith("openvino-fp32-abababababababab-")
    assert "avx2" in compiled_cache.cpu_identity() or "|" in compiled_cache.cpu_identity()


@needs_openvino
def test_warm_start_imports_the_entry_and_answers_the_same(tiny_onnx: Path, tmp_path: Path) -> None:
    cold = _ov(tiny_onnx, tmp_path)
    info = _cache(cold)
    assert info["hit"] is False
    folder = Path(info["folder"])
    assert folder.parent == tmp_path and compiled_cache.snapshot(folder)  # a blob was written
    key = json.loads((folder / "key.json").read_text())
    assert key["model_sha256"] == cold.sha and key["precision"] == "fp32"
    assert key["cpu"] == compiled_cache.cpu_identity()
    blobs = compiled_cache.snapshot(folder)
    warm = _ov(tiny_onnx, tmp_path)
    assert _cache(warm) == {**_cache(warm), "folder": str(folder), "hit": True}
    assert compiled_cache.snapshot(folder) == blobs  # imported, not rewritten
    np.testing.assert_array_equal(_descs(warm), _descs(cold))
    assert warm.engine_info()["candidates"][0]["cache"]["hit"] is True
    # no cache: nothing written anywhere, the same answers
    plain = _ov(tiny_onnx, None)
    assert set(_cache(plain)) == {"compile_s"}
    np.testing.assert_array_equal(_descs(plain), _descs(cold))


@needs_openvino
def test_a_changed_key_does_not_reuse_the_old_entry(
    tiny_onnx: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    first = Path(_cache(_ov(tiny_onnx, tmp_path))["folder"])
    before = compiled_cache.snapshot(first)
    # the same data directory on another CPU (say, copied to a machine with AVX-512)
    monkeypatch.setattr(compiled_cache, "cpu_identity", lambda: "Other CPU|avx2 avx512f fma")
    other = _ov(tiny_onnx, tmp_path)
    info = _cache(other)
    assert info["hit"] is False and Path(info["folder"]) != first
    assert compiled_cache.snapshot(Path(info["folder"]))  # its own blob
    assert compiled_cache.snapshot(first) == before  # the old entry untouched
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_dir()) == sorted(
        [first.name, Path(info["folder"]).name]
    )
    assert len(list(tmp_path.glob("choice-*.json"))) == 2  # the engine choice per CPU too


@needs_openvino
@pytest.mark.parametrize("damage", ["garbage", "truncated", "empty", "directory"])
def test_a_corrupt_entry_does_not_break_start_up(
    tiny_onnx: Path, tmp_path: Path, damage: str
) -> None:
    reference = _descs(_ov(tiny_onnx, None))
    folder = Path(_cache(_ov(tiny_onnx, tmp_path))["folder"])
    for blob in (p for p in folder.iterdir() if p.suffix == ".blob"):
        data = blob.read_bytes()
        if damage == "garbage":
            blob.write_bytes(np.random.default_rng(0).bytes(len(data)))
        elif damage == "truncated":
            blob.write_bytes(data[: len(data) // 2])
        elif damage == "empty":
            blob.write_bytes(b"")
        else:
            blob.unlink()
            blob.mkdir()
    e = _ov(tiny_onnx, tmp_path)
    assert _cache(e)["hit"] is False  # compiled again
    np.testing.assert_array_equal(_descs(e), reference)
    if damage != "directory":  # and the entry is whole again for the next start
        assert _cache(_ov(tiny_onnx, tmp_path))["hit"] is True


@needs_openvino
def test_an_unusable_cache_folder_falls_back_to_compiling(tiny_onnx: Path, tmp_path: Path) -> None:
    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("x")
    e = _ov(tiny_onnx, not_a_dir)
    assert set(_cache(e)) == {"compile_s"}
    assert _descs(e).shape == (2, e.descriptor_dim)


def test_settings_put_the_cache_under_the_data_dir(tmp_path: Path) -> None:
    from service.factory import get_engine
    from service.settings import DEMO_MODEL, Settings

    # ONNX Runtime: where the cache goes does not depend on the engine, and auto's cold start
    # would measure every engine three times over
    ort = {"path": DEMO_MODEL, "engine": "onnxruntime"}
    s = Settings(model=ort, index={"data_dir": tmp_path})
    assert get_engine(s, warmup=False).cache_dir == tmp_path / "compiled"
    s = Settings(model={**ort, "cache_dir": tmp_path / "c"})
    assert get_engine(s, warmup=False).cache_dir == tmp_path / "c"
    s = Settings(model={**ort, "compile_cache": False})
    assert get_engine(s, warmup=False).cache_dir is None


@needs_openvino
def test_an_unchecked_manifest_sha_does_not_name_the_entry(tiny_onnx: Path, tmp_path: Path) -> None:
    """With check_sha=False the key is the file's own sha, not what the manifest claims."""
    import shutil

    model = tmp_path / "model" / "model.onnx"
    model.parent.mkdir()
    shutil.copy(tiny_onnx, model)
    manifest = json.loads((tiny_onnx.parent / "manifest.json").read_text())
    manifest["sha256"] = "0" * 64  # a manifest that lies (or is stale)
    (model.parent / "manifest.json").write_text(json.dumps(manifest))
    e = Engine(
        model,
        threads=1,
        engine="openvino",
        precision="fp32",
        cache_dir=tmp_path / "cache",
        check_sha=False,
    )
    key = json.loads((Path(_cache(e)["folder"]) / "key.json").read_text())
    assert e.sha == "0" * 64
    assert key["model_sha256"] == compiled_cache.file_sha256(model) != e.sha


def test_the_cpu_name_is_the_identity_before_its_flags() -> None:
    from service.model.compiled_cache import cpu_flags, cpu_identity, cpu_name

    name, _, flags = cpu_identity().partition("|")
    assert name == cpu_name() != ""
    assert set(flags.split()) == cpu_flags()
