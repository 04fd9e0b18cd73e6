"""Engine choice at start: ONNX Runtime, OpenVINO, or the fastest that passes the parity gate."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from service.errors import ManifestError
from service.model.engine import PARITY_COSINE, Engine, openvino_precisions, parity

pytestmark = pytest.mark.skipif(not openvino_precisions(), reason="openvino not installed")


def clouds(n: int, b: int = 3) -> np.ndarray:
    rng = np.random.default_rng(7)
    return rng.uniform(-0.6, 0.6, size=(b, n, 3)).astype(np.float32)


def test_parity_gate_on_known_descriptors() -> None:
    rng = np.random.default_rng(0)
    ref = rng.normal(size=(6, 32)).astype(np.float32)
    assert parity(ref, ref * 3.0)[2]  # scale does not matter
    cos, same, ok = parity(ref, ref + 0.05 * rng.normal(size=ref.shape).astype(np.float32))
    assert cos < PARITY_COSINE and not ok
    swapped = ref.copy()
    swapped[[0, 1]] = ref[[1, 0]]  # near 1.0 cosine nowhere: both the cosine and top-1 fail
    cos, same, ok = parity(ref, swapped)
    assert not ok and not same


def test_openvino_matches_onnxruntime(tiny_onnx: Path) -> None:
    ort = Engine(tiny_onnx, threads=1)
    ov = Engine(tiny_onnx, threads=1, engine="openvino", precision="fp32")
    assert (ort.engine_name, ort.precision) == ("onnxruntime", "fp32") and ort.candidates == []
    assert (ov.engine_name, ov.precision) == ("openvino", "fp32")
    [cand] = ov.candidates
    assert cand.passed and cand.cosine_min >= PARITY_COSINE and cand.same_top1
    pts = clouds(ort.num_points)
    a, b = ort.embed(pts), ov.embed(pts)
    cos = np.sum(a.descriptors * b.descriptors, axis=1)
    assert (cos >= PARITY_COSINE).all(), cos
    np.testing.assert_allclose(a.attention, b.attention, atol=1e-3)
    # deterministic and batch-invariant to 1e-4
    again = ov.embed(pts)
    np.testing.assert_array_equal(again.descriptors, b.descriptors)
    one = np.concatenate([ov.embed(p[None]).descriptors for p in pts])
    np.testing.assert_allclose(one, b.descriptors, atol=1e-4)


def test_auto_keeps_the_fastest_passing_candidate(tiny_onnx: Path) -> None:
    e = Engine(tiny_onnx, threads=1, engine="auto")
    info = e.engine_info()
    rows = {(c["engine"], c["precision"]): c for c in info["candidates"]}
    assert {("onnxruntime", "fp32"), ("openvino", "fp32"), ("openvino", "bf16")} <= set(rows)
    passed = [c for c in info["candidates"] if c["passed"]]
    assert rows["onnxruntime", "fp32"]["passed"] and passed
    best = min(passed, key=lambda c: c["model_ms"])
    assert (info["engine"], info["precision"]) == (best["engine"], best["precision"])
    if "bf16" not in openvino_precisions():
        assert not rows["openvino", "bf16"]["passed"]
        assert rows["openvino", "bf16"]["note"] == "no bf16 on this CPU"
    assert e.embed(clouds(e.num_points, 1)).descriptors.shape == (1, e.descriptor_dim)


def test_unavailable_precisions_are_refused(tiny_onnx: Path) -> None:
    with pytest.raises(ManifestError, match="int8 runs on ONNX Runtime only"):
        Engine(tiny_onnx, threads=1, engine="openvino", precision="int8")
    with pytest.raises(ManifestError, match="onnxruntime runs the model as stored"):
        Engine(tiny_onnx, threads=1, engine="onnxruntime", precision="bf16")
    if "bf16" not in openvino_precisions():
        with pytest.raises(ManifestError, match="no bf16 on this CPU"):
            Engine(tiny_onnx, threads=1, engine="openvino", precision="bf16")
    with pytest.raises(ValueError):
        Engine(tiny_onnx, threads=1, engine="tensorrt")


def test_openvino_compiles_a_stream_per_concurrent_caller(tiny_onnx: Path) -> None:
    # with one stream two callers' infer requests queue on it (half the throughput of ORT)
    import threading

    ov = Engine(tiny_onnx, threads=1, engine="openvino", precision="fp32", streams=2)
    compiled = ov._runner.compiled
    assert compiled.get_property("NUM_STREAMS") == 2
    assert compiled.get_property("INFERENCE_NUM_THREADS") == 2  # threads per stream x streams
    assert ov.engine_info()["streams"] == 2 and ov.engine_info()["threads"] == 1
    one = Engine(tiny_onnx, threads=1, engine="openvino", precision="fp32")
    assert one._runner.compiled.get_property("NUM_STREAMS") == 1
    pts = clouds(ov.num_points, 4)
    want = one.embed(pts).descriptors
    got: dict[int, np.ndarray] = {}

    def call(i: int) -> None:
        for _ in range(3):
            got[i] = ov.embed(pts[i : i + 1]).descriptors[0]

    threads = [threading.Thread(target=call, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i in range(4):
        np.testing.assert_allclose(got[i], want[i], atol=1e-4)
    with pytest.raises(ValueError, match="streams"):
        Engine(tiny_onnx, threads=1, warmup=False, streams=0)
