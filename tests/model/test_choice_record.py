"""auto's engine choice, measured at the first start and recorded in the compiled-model cache: a
warm start reads it and gates the chosen engine alone (nothing timed), and a record that is
damaged, made for other settings, or whose chosen engine fails the gate now is measured again.
Real engines throughout (ONNX Runtime, OpenVINO) on the tiny test model."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from service.model.engine import Engine, openvino_precisions
from service.settings import ModelSettings, Settings

needs_openvino = pytest.mark.skipif(not openvino_precisions(), reason="openvino not installed")
REWRITES = {"fold_bn": True, "long_max": True, "tile_max": True}  # the settings' defaults


def _start(model: Path, cache: Path | None, engine: str = "auto", **kw) -> Engine:
    return Engine(model, engine=engine, cache_dir=cache, **{"threads": 1, **REWRITES, **kw})


def _records(cache: Path) -> list[Path]:
    return sorted(cache.glob("choice-*.json"))


def _descs(e: Engine) -> np.ndarray:
    pts = np.random.default_rng(5).uniform(-0.5, 0.5, size=(2, e.num_points, 3))
    return e.embed(pts.astype(np.float32)).descriptors


def _served(e: Engine) -> tuple[str, str, str]:
    return e.engine_name, e.precision, e.rewrite


def test_auto_is_the_default_engine() -> None:
    assert ModelSettings().engine == "auto"
    assert Settings().model.engine == "auto" and Settings().model.compile_cache is True


@needs_openvino
def test_a_cold_start_measures_and_records_then_a_warm_start_reads_it(
    tiny_onnx: Path, tmp_path: Path
) -> None:
    cold = _start(tiny_onnx, tmp_path)
    choice = cold.engine_info()["choice"]
    assert choice["cached"] is False and choice["measure_s"] > 0
    [path] = _records(tmp_path)
    assert choice["record"] == str(path)
    record = json.loads(path.read_text())
    served = _served(cold)
    assert tuple(record["chosen"][k] for k in ("engine", "precision", "rewrite")) == served
    assert record["candidates"] == cold.engine_info()["candidates"]
    assert record["measured_at"] == choice["measured_at"]
    key = record["key"]
    assert key["model_sha256"] == cold.sha and key["threads"] == 1 and key["streams"] == 1
    assert (key["engine"], key["precision"]) == ("auto", "auto")
    assert key["fold_bn"] == ["openvino"] and key["long_max"] == ["onnxruntime"]
    assert key["onnxruntime"] and key["openvino"] and key["cpu"]
    written = path.read_bytes()

    warm = _start(tiny_onnx, tmp_path)
    info = warm.engine_info()
    assert info["choice"]["cached"] is True and info["choice"]["record"] == str(path)
    assert info["choice"]["measured_at"] == choice["measured_at"]
    assert _served(warm) == served
    # the candidates as measured at the cold start: nothing was timed again
    then = {(c.engine, c.precision, c.rewrite): c.model_ms for c in cold.candidates}
    assert {(c.engine, c.precision, c.rewrite): c.model_ms for c in warm.candidates} == then
    chosen = next(c for c in warm.candidates if (c.engine, c.precision, c.rewrite) == served)
    assert chosen.passed and chosen.cosine_min >= 0.999  # gated again at this start
    assert path.read_bytes() == written and _records(tmp_path) == [path]
    np.testing.assert_allclose(_descs(warm), _descs(cold), atol=1e-6)


@pytest.fixture(scope="module")
def measured(tiny_onnx: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Engine]:
    """A cache folder with auto's record (and compiled model) from one cold start; each test
    works on its own copy."""
    cache = tmp_path_factory.mktemp("measured")
    return cache, _start(tiny_onnx, cache)


def _copy(measured: tuple[Path, Engine], tmp_path: Path) -> tuple[Path, Path, dict]:
    """(the test's cache folder, its record, the record's JSON)."""
    shutil.copytree(measured[0], tmp_path / "cache")
    [path] = _records(tmp_path / "cache")
    return tmp_path / "cache", path, json.loads(path.read_text())


@needs_openvino
@pytest.mark.parametrize("damage", ["garbage", "truncated", "a list", "no chosen", "candidates"])
def test_a_damaged_record_is_measured_again(
    tiny_onnx: Path, tmp_path: Path, measured, damage: str, caplog: pytest.LogCaptureFixture
) -> None:
    cache, path, record = _copy(measured, tmp_path)
    if damage == "garbage":
        path.write_bytes(np.random.default_rng(0).bytes(300))
    elif damage == "truncated":
        path.write_text(path.read_text()[:200])
    elif damage == "a list":
        path.write_text("[]")
    elif damage == "no chosen":
        del record["chosen"]
        path.write_text(json.dumps(record))
    else:
        record["candidates"][0]["speed"] = 1  # a field a candidate does not have
        path.write_text(json.dumps(record))
    with caplog.at_level("WARNING"):
        e = _start(tiny_onnx, cache)
    choice = e.engine_info()["choice"]
    assert choice["cached"] is False  # measured again, started all the same
    assert "engine choice record" in caplog.text or "unreadable" in choice["stale"]
    np.testing.assert_allclose(_descs(e), _descs(measured[1]), atol=1e-3)
    # and written whole again: the next start reads it
    assert json.loads(path.read_text())["key"] == record["key"]
    assert _start(tiny_onnx, cache).engine_info()["choice"]["cached"] is True


@needs_openvino
@pytest.mark.parametrize("change", [{"threads": 2}, {"tile_max": False}, {"streams": 2}])
def test_a_changed_setting_misses_the_record(
    tiny_onnx: Path, tmp_path: Path, measured, change: dict
) -> None:
    cache, first, _ = _copy(measured, tmp_path)
    before = first.read_bytes()
    other = _start(tiny_onnx, cache, **change)
    assert other.engine_info()["choice"]["cached"] is False
    assert len(_records(cache)) == 2 and first.read_bytes() == before  # its own record
    assert _start(tiny_onnx, cache, **change).engine_info()["choice"]["cached"] is True


@needs_openvino
def test_a_chosen_engine_that_fails_the_gate_now_is_measured_again(
    tiny_onnx: Path, tmp_path: Path
) -> None:
    """OpenVINO alone is chosen (so the warm start gates it), then the record's reference
    descriptors are swapped between clouds (whole, with their checksum): the chosen engine no
    longer matches them, and the start measures again and writes a correct record."""
    ov = {"engine": "openvino", "precision": "fp32"}
    _start(tiny_onnx, tmp_path, **ov)
    [path] = _records(tmp_path)
    record = json.loads(path.read_text())
    ref = np.asarray(record["reference"]["descriptors"], dtype=np.float32)
    swapped = np.roll(ref, 1, axis=0)
    record["reference"]["descriptors"] = swapped.tolist()
    record["reference"]["sha256"] = hashlib.sha256(swapped.tobytes()).hexdigest()
    path.write_text(json.dumps(record))
    e = _start(tiny_onnx, tmp_path, **ov)
    choice = e.engine_info()["choice"]
    assert choice["cached"] is False and "fails the gate now" in choice["stale"]
    assert _served(e)[:2] == ("openvino", "fp32")
    fixed = json.loads(path.read_text())["reference"]["descriptors"]
    np.testing.assert_array_equal(np.asarray(fixed, np.float32), ref)
    assert _start(tiny_onnx, tmp_path, **ov).engine_info()["choice"]["cached"] is True


@needs_openvino
@pytest.mark.parametrize("edit", ["rewrite", "bf16", "int8"])
def test_a_record_whose_choice_this_start_cannot_serve_is_measured_again(
    tiny_onnx: Path, tmp_path: Path, measured, edit: str
) -> None:
    cache, path, record = _copy(measured, tmp_path)
    if edit == "rewrite":  # a graph this start's rewrites do not make
        record["chosen"] = {"engine": "openvino", "precision": "fp32", "rewrite": "fold_bn/999"}
    elif edit == "bf16":
        if "bf16" in openvino_precisions():
            pytest.skip("this CPU runs bf16")
        record["chosen"] = {"engine": "openvino", "precision": "bf16", "rewrite": ""}
    else:  # int8 is refused for the tiny model (it calibrates on 4096-point clouds)
        record["chosen"] = {"engine": "onnxruntime", "precision": "int8", "rewrite": ""}
    path.write_text(json.dumps(record))
    e = _start(tiny_onnx, cache)
    choice = e.engine_info()["choice"]
    assert choice["cached"] is False and choice["stale"]
    assert _served(e) == _served(measured[1]) or e.precision == "fp32"
    assert json.loads(path.read_text())["chosen"]["rewrite"] == e.rewrite
    np.testing.assert_allclose(_descs(e), _descs(measured[1]), atol=1e-3)


def test_without_the_cache_every_start_measures(tiny_onnx: Path) -> None:
    for _ in range(2):
        e = _start(tiny_onnx, None, engine="auto", precision="fp32")
        choice = e.engine_info()["choice"]
        assert choice["cached"] is False and choice["record"] is None
        assert choice["measure_s"] > 0 and e.candidates


def test_onnxruntime_alone_has_no_choice_to_record(tiny_onnx: Path, tmp_path: Path) -> None:
    e = _start(tiny_onnx, tmp_path, engine="onnxruntime")
    assert e.engine_info()["choice"] == {"cached": False} and e.candidates == []
    assert _records(tmp_path) == []
