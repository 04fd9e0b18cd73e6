"""BatchNormalization folding (service/model/graph_rewrite.py): the rules on hand-built graphs,
exactly, and the shipped demo model through real ONNX Runtime (and OpenVINO where installed)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest
from onnx import TensorProto, helper, numpy_helper

from service.model import compiled_cache, graph_rewrite
from service.model.engine import FOLD_BN_ENGINES, Engine, gate_clouds, openvino_precisions
from service.model.graph_rewrite import FOLD_BN_TAG, fold_batchnorm
from service.pointcloud.grouping import group_batch
from service.settings import DEMO_MODEL

EPS = 1e-3
RNG = np.random.default_rng(16)


def _bn_params(prefix: str, c: int) -> list[onnx.TensorProto]:
    gamma = RNG.uniform(0.5, 2.0, c).astype(np.float32)
    beta = RNG.normal(size=c).astype(np.float32)
    mean = RNG.normal(size=c).astype(np.float32)
    var = RNG.uniform(0.1, 3.0, c).astype(np.float32)
    return [
        numpy_helper.from_array(v, f"{prefix}.{n}")
        for v, n in zip((gamma, beta, mean, var), "gbmv", strict=True)
    ]


def _bn(x: str, y: str, prefix: str) -> onnx.NodeProto:
    names = [f"{prefix}.{n}" for n in "gbmv"]
    return helper.make_node("BatchNormalization", [x, *names], [y], name=prefix, epsilon=EPS)


def _model(nodes, inputs, outputs, inits) -> onnx.ModelProto:
    graph = helper.make_graph(nodes, "g", inputs, outputs, inits)
    return helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)])


def _vi(name: str, shape) -> onnx.ValueInfoProto:
    return helper.make_tensor_value_info(name, TensorProto.FLOAT, shape)


def _w(name: str, shape) -> onnx.TensorProto:
    return numpy_helper.from_array(RNG.normal(size=shape).astype(np.float32), name)


def _run(model: onnx.ModelProto, feeds: dict[str, np.ndarray]) -> list[np.ndarray]:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    sess = ort.InferenceSession(model.SerializeToString(), opts, providers=["CPUExecutionProvider"])
    return sess.run(None, feeds)


def _count(model: onnx.ModelProto, op: str = "BatchNormalization") -> int:
    return sum(n.op_type == op for n in model.graph.node)


def _init(model: onnx.ModelProto, name: str) -> np.ndarray:
    [t] = [i for i in model.graph.initializer if i.name == name]
    return numpy_helper.to_array(t)


def _per_point_mlp() -> onnx.ModelProto:
    """The exported pattern: (B, N, K) MatMul -> Reshape (-1, C) -> BN -> Reshape -> Relu, with
    the weight stored fp16 behind a Cast and the Reshape shapes computed from Shape."""
    n, k, c = 32, 5, 6
    w16 = numpy_helper.from_array(RNG.normal(size=(k, c)).astype(np.float16), "w16")
    consts = {
        "i0": np.array(0, np.int64),
        "i1": np.array(1, np.int64),
        "i2": np.array(2, np.int64),
        "ax0": np.array([0], np.int64),
        "minus1": np.array([-1], np.int64),
    }
    inits = [w16, *(numpy_helper.from_array(v, k_) for k_, v in consts.items())]
    g = helper.make_node
    nodes = [
        g("Cast", ["w16"], ["w"], to=TensorProto.FLOAT),
        g("MatMul", ["x", "w"], ["y"]),
        g("Shape", ["y"], ["sy"]),
        *(g("Gather", ["sy", f"i{i}"], [f"d{i}"], axis=0) for i in range(3)),
        *(g("Unsqueeze", [f"d{i}", "ax0"], [f"u{i}"]) for i in range(3)),
        g("Concat", ["minus1", "u2"], ["flat_shape"], axis=0),
        g("Concat", ["u0", "u1", "u2"], ["back_shape"], axis=0),
        g("Reshape", ["y", "flat_shape"], ["flat"]),
        _bn("flat", "normed", "bn"),
        g("Reshape", ["normed", "back_shape"], ["back"]),
        g("Relu", ["back"], ["out"]),
    ]
    return _model(
        nodes, [_vi("x", ["b", n, k])], [_vi("out", ["b", n, c])], inits + _bn_params("bn", c)
    )


def _expected_weight(model: onnx.ModelProto, w: np.ndarray, prefix: str = "bn") -> np.ndarray:
    gamma, var = _init(model, f"{prefix}.g"), _init(model, f"{prefix}.v")
    s = gamma.astype(np.float64) / np.sqrt(var.astype(np.float64) + EPS)
    return (w.astype(np.float64) * s).astype(np.float32)


def test_exported_pattern_folds_exactly() -> None:
    model = _per_point_mlp()
    folded, report = fold_batchnorm(model)
    assert (report.bn_before, report.bn_after, report.folded) == (1, 0, ["bn"])
    assert _count(folded) == 0 and _count(model) == 1  # the input model is left as it was
    onnx.checker.check_model(folded)
    [mm] = [n for n in folded.graph.node if n.op_type == "MatMul"]
    w = _init(model, "w16").astype(np.float32)
    np.testing.assert_array_equal(_init(folded, mm.input[1]), _expected_weight(model, w))
    [add] = [n for n in folded.graph.node if n.op_type == "Add"]
    assert add.input[0] == mm.output[0]  # the shift sits on the MatMul's output
    gamma, beta, mean, var = (_init(model, f"bn.{n}").astype(np.float64) for n in "gbmv")
    s = gamma / np.sqrt(var + EPS)
    np.testing.assert_allclose(_init(folded, add.input[1]), beta - mean * s, rtol=1e-6)
    assert not any(i.name in ("w16", "bn.g", "bn.v") for i in folded.graph.initializer)
    x = RNG.normal(size=(3, 32, 5)).astype(np.float32)
    np.testing.assert_allclose(_run(folded, {"x": x})[0], _run(model, {"x": x})[0], atol=1e-5)


def test_transpose_that_keeps_the_channel_axis_folds() -> None:
    nodes = [
        helper.make_node("MatMul", ["x", "w"], ["y"]),
        helper.make_node("Transpose", ["y"], ["t"], perm=[0, 2, 1]),  # (B, C, N): channel axis 1
        _bn("t", "out", "bn"),
    ]
    model = _model(
        nodes, [_vi("x", [2, 7, 4])], [_vi("out", None)], [_w("w", (4, 3)), *_bn_params("bn", 3)]
    )
    folded, report = fold_batchnorm(model)
    assert report.folded == ["bn"] and _count(folded) == 0
    x = RNG.normal(size=(2, 7, 4)).astype(np.float32)
    np.testing.assert_allclose(_run(folded, {"x": x})[0], _run(model, {"x": x})[0], atol=1e-5)


def test_bn_statistics_shared_through_identity_fold() -> None:
    """torch.onnx stores equal initialisers once and reads the copies through Identity nodes
    (a network trained with frozen BN has every layer's running mean 0 and variance 1)."""
    mean, var = np.zeros(3, np.float32), np.ones(3, np.float32)
    inits = [
        _w("w1", (4, 3)),
        _w("w2", (3, 3)),
        numpy_helper.from_array(mean, "m"),
        numpy_helper.from_array(var, "v"),
        *(
            numpy_helper.from_array(RNG.uniform(0.5, 2, 3).astype(np.float32), f"g{i}")
            for i in (1, 2)
        ),
        *(numpy_helper.from_array(RNG.normal(size=3).astype(np.float32), f"b{i}") for i in (1, 2)),
    ]
    g = helper.make_node
    nodes = [
        *(g("Identity", [t], [f"{t}{i}"]) for t in ("m", "v") for i in (1, 2)),
        g("MatMul", ["x", "w1"], ["y1"]),
        g("BatchNormalization", ["y1", "g1", "b1", "m1", "v1"], ["n1"], name="bn1", epsilon=EPS),
        g("MatMul", ["n1", "w2"], ["y2"]),
        g("BatchNormalization", ["y2", "g2", "b2", "m2", "v2"], ["out"], name="bn2", epsilon=EPS),
    ]
    model = _model(nodes, [_vi("x", [5, 4])], [_vi("out", [5, 3])], inits)
    folded, report = fold_batchnorm(model)
    assert sorted(report.folded) == ["bn1", "bn2"] and _count(folded) == 0
    assert _count(folded, "Identity") == 0  # the copies went with the BNs they fed
    onnx.checker.check_model(folded)
    x = RNG.normal(size=(5, 4)).astype(np.float32)
    np.testing.assert_allclose(_run(folded, {"x": x})[0], _run(model, {"x": x})[0], atol=1e-5)


def test_gemm_takes_the_bn_in_its_c() -> None:
    nodes = [
        helper.make_node("Gemm", ["x", "w", "c"], ["y"], transB=1, alpha=0.5, beta=2.0),
        _bn("y", "out", "bn"),
    ]
    inits = [_w("w", (3, 4)), _w("c", (3,)), *_bn_params("bn", 3)]
    model = _model(nodes, [_vi("x", [5, 4])], [_vi("out", [5, 3])], inits)
    folded, report = fold_batchnorm(model)
    assert report.folded == ["bn"] and _count(folded) == 0 and _count(folded, "Add") == 0
    [gemm] = folded.graph.node
    assert gemm.output[0] == "out"  # the graph output keeps its name
    x = RNG.normal(size=(5, 4)).astype(np.float32)
    np.testing.assert_allclose(_run(folded, {"x": x})[0], _run(model, {"x": x})[0], atol=1e-5)


def _left_alone(model: onnx.ModelProto, why: str) -> None:
    folded, report = fold_batchnorm(model)
    assert report.folded == [] and report.bn_after == report.bn_before
    assert all(why in reason for reason in report.skipped.values()), report.skipped
    assert folded.graph == model.graph


def test_weight_shared_by_two_matmuls_is_left_alone() -> None:
    nodes = [
        helper.make_node("MatMul", ["x", "w"], ["y1"]),
        helper.make_node("MatMul", ["x2", "w"], ["y2"]),
        _bn("y1", "out1", "bn"),
        _bn("y2", "out2", "bn2"),
    ]
    inits = [_w("w", (4, 3)), *_bn_params("bn", 3), *_bn_params("bn2", 3)]
    inputs = [_vi("x", [5, 4]), _vi("x2", [5, 4])]
    _left_alone(_model(nodes, inputs, [_vi("out1", None), _vi("out2", None)], inits), "shared")


def test_fp16_weight_shared_behind_two_casts_is_left_alone() -> None:
    w16 = numpy_helper.from_array(RNG.normal(size=(4, 3)).astype(np.float16), "w16")
    nodes = [
        helper.make_node("Cast", ["w16"], ["wa"], to=TensorProto.FLOAT),
        helper.make_node("Cast", ["w16"], ["wb"], to=TensorProto.FLOAT),
        helper.make_node("MatMul", ["x", "wa"], ["y"]),
        helper.make_node("MatMul", ["x", "wb"], ["z"]),
        _bn("y", "out", "bn"),
    ]
    outputs = [_vi("out", None), _vi("z", None)]
    _left_alone(_model(nodes, [_vi("x", [5, 4])], outputs, [w16, *_bn_params("bn", 3)]), "shared")


def test_weight_that_is_a_graph_input_is_left_alone() -> None:
    nodes = [helper.make_node("MatMul", ["x", "w"], ["y"]), _bn("y", "out", "bn")]
    inputs = [_vi("x", [5, 4]), _vi("w", [4, 3])]
    _left_alone(_model(nodes, inputs, [_vi("out", None)], _bn_params("bn", 3)), "graph input")


def test_quantised_weight_is_left_alone() -> None:
    q = numpy_helper.from_array(RNG.integers(-100, 100, (4, 3)).astype(np.int8), "wq")
    scale = numpy_helper.from_array(np.array(0.01, np.float32), "scale")
    zero = numpy_helper.from_array(np.array(0, np.int8), "zero")
    nodes = [
        helper.make_node("DequantizeLinear", ["wq", "scale", "zero"], ["w"]),
        helper.make_node("MatMul", ["x", "w"], ["y"]),
        _bn("y", "out", "bn"),
    ]
    inits = [q, scale, zero, *_bn_params("bn", 3)]
    _left_alone(_model(nodes, [_vi("x", [5, 4])], [_vi("out", None)], inits), "quantised")


def test_bn_over_the_matmuls_row_axis_is_left_alone() -> None:
    nodes = [
        helper.make_node("MatMul", ["x", "w"], ["y"]),  # (6, 4)
        helper.make_node("Transpose", ["y"], ["t"], perm=[1, 0]),  # (4, 6): BN channels = rows
        _bn("t", "out", "bn"),
    ]
    inits = [_w("w", (3, 4)), *_bn_params("bn", 6)]
    _left_alone(_model(nodes, [_vi("x", [6, 3])], [_vi("out", None)], inits), "channel axis")


def test_reshape_that_splits_the_channel_axis_is_left_alone() -> None:
    shape = numpy_helper.from_array(np.array([-1, 2], np.int64), "shape")
    nodes = [
        helper.make_node("MatMul", ["x", "w"], ["y"]),  # (5, 4)
        helper.make_node("Reshape", ["y", "shape"], ["r"]),  # (10, 2)
        _bn("r", "out", "bn"),
    ]
    inits = [_w("w", (3, 4)), shape, *_bn_params("bn", 2)]
    _left_alone(_model(nodes, [_vi("x", [5, 3])], [_vi("out", None)], inits), "mix the channel")


def test_matmul_output_read_elsewhere_is_left_alone() -> None:
    nodes = [
        helper.make_node("MatMul", ["x", "w"], ["y"]),
        helper.make_node("Relu", ["y"], ["side"]),
        _bn("y", "out", "bn"),
    ]
    inits = [_w("w", (3, 4)), *_bn_params("bn", 4)]
    outputs = [_vi("out", None), _vi("side", None)]
    _left_alone(_model(nodes, [_vi("x", [5, 3])], outputs, inits), "also read by Relu")


# the shipped demo model


@pytest.fixture(scope="module")
def demo() -> tuple[onnx.ModelProto, onnx.ModelProto, graph_rewrite.FoldReport]:
    model = onnx.load(str(DEMO_MODEL))
    folded, report = fold_batchnorm(model)
    return model, folded, report


@pytest.fixture(scope="module")
def demo_feeds() -> list[dict[str, np.ndarray]]:
    """The shipped example clouds through the service's grouping (the engine's gate inputs)."""
    from service.model.engine import grouping_params_from
    from service.model.manifest import load_manifest

    manifest = load_manifest(DEMO_MODEL)
    clouds = gate_clouds(manifest.num_points)
    assert len(clouds) >= 4
    return [group_batch(c[None], grouping_params_from(manifest)) for c in clouds]


def test_demo_model_loses_29_of_34_batchnorms(demo) -> None:
    model, folded, report = demo
    assert _count(model) == report.bn_before == 34
    assert _count(folded) == report.bn_after == 5 and len(report.folded) == 29
    # left: BNs over grouped-point differences / interpolations, and the int8 VLAD projection
    reasons = sorted(report.skipped.values())
    assert sum("comes from Sub" in r or "comes from Add /attention" in r for r in reasons) == 4
    assert any("comes from Add onnx::MatMul" in r for r in reasons)  # the DequantizeLinear one
    onnx.checker.check_model(folded)


def test_demo_model_outputs_match(demo, demo_feeds) -> None:
    model, folded, _ = demo
    batch = {k: np.concatenate([f[k] for f in demo_feeds]) for k in demo_feeds[0]}
    want_d, want_a = _run(model, batch)
    got_d, got_a = _run(folded, batch)
    # the demo's attention varies (trained against the town's labels): the folds of the
    # attention branch are not trivial on the shipped file either
    assert want_a.std(axis=1).min() > 0.05
    np.testing.assert_allclose(got_a, want_a, atol=1e-5)
    # descriptors: 1.4e-5 measured; the unrewritten model's own batch-4 vs batch-1 is 1.2e-5
    np.testing.assert_allclose(got_d, want_d, atol=3e-5)
    cos = (got_d * want_d).sum(1) / np.linalg.norm(got_d, axis=1) / np.linalg.norm(want_d, axis=1)
    assert cos.min() > 0.99999


def test_tiny_model_outputs_match_with_attention_that_varies(tiny_onnx: Path) -> None:
    """A random PCAN whose attention varies: the attention branch's folds are not trivial."""
    from service.model.engine import grouping_params_from
    from service.model.manifest import load_manifest

    model = onnx.load(str(tiny_onnx))
    folded, report = fold_batchnorm(model)
    assert report.folded and report.bn_after < report.bn_before
    manifest = load_manifest(tiny_onnx)
    rng = np.random.default_rng(3)
    clouds = rng.uniform(-1, 1, (3, manifest.num_points, 3)).astype(np.float32)
    batch = group_batch(clouds, grouping_params_from(manifest))
    want_d, want_a = _run(model, batch)
    got_d, got_a = _run(folded, batch)
    assert want_a.std(axis=1).min() > 1e-3  # attention is not constant: parity is not trivial
    np.testing.assert_allclose(got_a, want_a, atol=1e-5)
    np.testing.assert_allclose(got_d, want_d, atol=3e-5)


@pytest.fixture(scope="module")
def folded_engine() -> Engine:
    """ONNX Runtime on the folded graph (not the service's default: FOLD_BN_ENGINES)."""
    return Engine(DEMO_MODEL, threads=1, fold_bn=("onnxruntime",))


def test_engine_serves_the_folded_graph_after_the_gate(folded_engine: Engine) -> None:
    e = folded_engine
    info = e.engine_info()
    assert (info["engine"], info["rewrite"]["applied"]) == ("onnxruntime", FOLD_BN_TAG)
    assert info["rewrite"]["bn_after"] == 5 and info["rewrite"]["folded"] == 29
    [cand] = e.candidates  # the gate ran, against ORT on the file as stored
    assert cand.passed and cand.rewrite == FOLD_BN_TAG and cand.cosine_min > 0.99999
    assert e.sha == compiled_cache.file_sha256(DEMO_MODEL)  # the file is the one shipped
    plain = Engine(DEMO_MODEL, threads=1)
    assert plain.engine_info()["rewrite"] == {
        "fold_bn": [],
        "long_max": [],
        "tile_max": [],
        "applied": "",
    }
    clouds = gate_clouds(e.num_points)[:4]
    np.testing.assert_allclose(
        e.embed(clouds).descriptors, plain.embed(clouds).descriptors, atol=3e-5
    )


def test_folded_engine_is_batch_invariant(folded_engine: Engine) -> None:
    clouds = gate_clouds(folded_engine.num_points)[:4]
    batched = folded_engine.embed(clouds)
    for i in range(len(clouds)):
        one = folded_engine.embed(clouds[i : i + 1])
        np.testing.assert_allclose(one.descriptors[0], batched.descriptors[i], atol=1e-4)
        np.testing.assert_allclose(one.attention[0], batched.attention[i], atol=1e-4)


def test_a_rewrite_failing_the_gate_falls_back_to_the_file(monkeypatch) -> None:
    real = graph_rewrite.fold_batchnorm

    def broken(model):  # a wrong fold: one folded weight scaled by 3
        folded, report = real(model)
        mm = next(n for n in folded.graph.node if n.input[1:] and "bn_folded" in n.input[1])
        [w] = [i for i in folded.graph.initializer if i.name == mm.input[1]]
        w.CopyFrom(numpy_helper.from_array(numpy_helper.to_array(w) * 3, w.name))
        return folded, report

    monkeypatch.setattr(graph_rewrite, "fold_batchnorm", broken)
    e = Engine(DEMO_MODEL, threads=1, fold_bn=("onnxruntime",))
    assert [(c.rewrite, c.passed) for c in e.candidates] == [(FOLD_BN_TAG, False), ("", True)]
    assert e.rewrite == "" and e.engine_info()["rewrite"]["applied"] == ""


def test_fold_bn_true_leaves_onnx_runtime_on_the_file() -> None:
    # the service's setting: ORT measured no faster folded, so it runs the file, ungated
    e = Engine(DEMO_MODEL, threads=1, fold_bn=True)
    assert e.fold_engines == FOLD_BN_ENGINES and "onnxruntime" not in FOLD_BN_ENGINES
    assert e.rewrite == "" and e.candidates == []
    # an ORT-only start builds no folded engine, so it does not pay for the fold either
    assert "folded" not in e.engine_info()["rewrite"]
    with pytest.raises(ValueError, match="fold_bn"):
        Engine(DEMO_MODEL, threads=1, warmup=False, fold_bn=("tensorrt",))


def test_cache_key_names_the_rewrite() -> None:
    key = compiled_cache.CacheKey("ab" * 32, "openvino", "2026.5", "fp32", "cpu|avx2")
    before = "openvino-fp32-abababababababab-"
    assert key.folder_name().startswith(before)
    folded = replace(key, rewrite=FOLD_BN_TAG)
    assert folded.folder_name() != key.folder_name() and folded.folder_name().startswith(before)


@pytest.mark.slow  # over 40 s on CI's 2 cores; -m slow runs it (bench/RESULTS.md, "The suite")
@pytest.mark.skipif(not openvino_precisions(), reason="openvino not installed")
def test_openvino_runs_the_folded_graph_from_its_own_cache_entry(tmp_path: Path) -> None:
    def ov(fold: bool) -> Engine:
        return Engine(
            DEMO_MODEL,
            threads=1,
            engine="openvino",
            precision="fp32",
            cache_dir=tmp_path,
            fold_bn=fold,
        )

    plain, folded = ov(False), ov(True)
    [p], [f] = plain.candidates, folded.candidates
    assert f.passed and f.rewrite == FOLD_BN_TAG and f.cosine_min >= 0.9999
    assert (plain.rewrite, folded.rewrite) == ("", FOLD_BN_TAG)
    assert p.cache["folder"] != f.cache["folder"]
    assert (Path(f.cache["folder"]) / "key.json").read_text().count(FOLD_BN_TAG) == 1
    again = ov(True)
    assert again.candidates[0].cache["hit"] is True
    clouds = gate_clouds(plain.num_points)[:2]
    np.testing.assert_allclose(
        again.embed(clouds).descriptors, folded.embed(clouds).descriptors, atol=1e-6
    )


@pytest.mark.skipif(not openvino_precisions(), reason="openvino not installed")
def test_auto_gates_the_folded_openvino_against_onnx_runtime_on_the_file() -> None:
    e = Engine(DEMO_MODEL, threads=1, engine="auto", precision="fp32", fold_bn=True)
    rows = {c.engine: c for c in e.candidates}
    assert rows["onnxruntime"].rewrite == "" and rows["onnxruntime"].cosine_min > 0.9999999
    assert rows["openvino"].rewrite == FOLD_BN_TAG and rows["openvino"].passed
    assert e.rewrite == rows[e.engine_name].rewrite == e.engine_info()["rewrite"]["applied"]
