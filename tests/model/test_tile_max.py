"""Point-tiled max-pools (graph_rewrite.tile_point_max): hand-built graphs through real ONNX
Runtime, what cannot be proven is left alone, and the shipped demo model on ONNX Runtime and
OpenVINO, gated by the engine."""

from __future__ import annotations

import numpy as np
import onnx
import onnxruntime as ort
import pytest
from onnx import TensorProto, helper, numpy_helper

from service.model.engine import TILE_MAX_ENGINES, Engine, gate_clouds
from service.model.graph_rewrite import (
    FOLD_BN_TAG,
    LONG_MAX_TAG,
    TILE_MAX_TAG,
    fold_batchnorm,
    split_long_max,
    tile_point_max,
)
from service.settings import DEMO_MODEL

RNG = np.random.default_rng(16)
N, K, C = 1024, 8, 24  # points, input and output channels of the hand-built layer


def _f32(name: str, value: np.ndarray) -> onnx.TensorProto:
    return numpy_helper.from_array(np.asarray(value, np.float32), name)


def _i64(name: str, *values: int) -> onnx.TensorProto:
    return numpy_helper.from_array(np.array(values, np.int64), name)


def _model(nodes, inits, points: int = N, outputs=("y",)) -> onnx.ModelProto:
    graph = helper.make_graph(
        nodes,
        "g",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["b", points, K])],
        [helper.make_tensor_value_info(o, TensorProto.FLOAT, None) for o in outputs],
        inits,
    )
    return helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)])


def _layer(bias_shape=(C,), scale=True) -> tuple[list, list]:
    """max_n relu((x_n W + b) * s): MatMul, Add, Mul by per-channel constants, Relu, max."""
    nodes = [
        helper.make_node("MatMul", ["x", "W"], ["m"], name="mm"),
        helper.make_node("Add", ["b", "m"], ["a"], name="add"),  # the constant first
        helper.make_node("Mul", ["a", "s"], ["u"], name="mul"),
        helper.make_node("Relu", ["u" if scale else "a"], ["r"], name="relu"),
        helper.make_node("ReduceMax", ["r", "ax"], ["y"], keepdims=0, name="max"),
    ]
    if not scale:
        del nodes[2]
    inits = [
        _f32("W", RNG.normal(size=(K, C))),
        _f32("b", RNG.normal(size=bias_shape)),
        _f32("s", RNG.uniform(0.5, 2.0, size=(C,))),
        _i64("ax", 1),
    ]
    return nodes, inits


def _run(model: onnx.ModelProto, x: np.ndarray, names=("y",)) -> list[np.ndarray]:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    sess = ort.InferenceSession(model.SerializeToString(), opts, providers=["CPUExecutionProvider"])
    return sess.run(list(names), {"x": x})


def _ops(model: onnx.ModelProto) -> list[str]:
    return [n.op_type for n in model.graph.node]


def test_a_point_layer_and_its_max_run_tile_by_tile() -> None:
    model = _model(*_layer())
    out, report = tile_point_max(model, tiles=4)
    assert report.rewritten == {"max": 4} and not report.skipped
    ops = _ops(out)
    assert ops[0] == "Split" and ops[-1] == "Max"
    assert [ops.count(o) for o in ("MatMul", "Add", "Mul", "Relu", "ReduceMax")] == [4] * 5
    x = RNG.normal(size=(3, N, K)).astype(np.float32)
    [want], [got] = _run(model, x), _run(out, x)
    ref = np.maximum((x @ _c(model, "W") + _c(model, "b")) * _c(model, "s"), 0).max(axis=1)
    assert got.shape == want.shape == (3, C)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(got, ref, rtol=1e-5, atol=1e-5)
    assert _ops(model)[0] == "MatMul"  # the input is a copy, untouched


def _c(model: onnx.ModelProto, name: str) -> np.ndarray:
    return next(numpy_helper.to_array(i) for i in model.graph.initializer if i.name == name)


def test_the_exporters_reshapes_and_two_stage_max_are_taken_whole() -> None:
    # as torch.onnx writes a folded T-Net layer: the MatMul's output Reshaped to (-1, C) and back
    # by shapes read off it at run time, then the export's split max (B, 32, 32, C), axis 1 twice
    nodes = [
        helper.make_node("MatMul", ["x", "W"], ["m"], name="mm"),
        helper.make_node("Add", ["m", "b"], ["a"], name="add"),
        helper.make_node("Shape", ["m"], ["m_shape"], name="shape"),
        helper.make_node("Reshape", ["a", "flat"], ["a2"], name="flatten"),
        helper.make_node("Reshape", ["a2", "m_shape"], ["a3"], name="unflatten"),
        helper.make_node("Relu", ["a3"], ["r"], name="relu"),
        helper.make_node("Reshape", ["r", "split"], ["r4"], name="R"),
        helper.make_node("ReduceMax", ["r4", "ax"], ["m1"], keepdims=0, name="M1"),
        helper.make_node("ReduceMax", ["m1", "ax"], ["y"], keepdims=0, name="M2"),
    ]
    inits = [
        _f32("W", RNG.normal(size=(K, C))),
        _f32("b", RNG.normal(size=(C,))),
        _i64("flat", -1, C),
        _i64("split", 0, 32, 32, -1),
        _i64("ax", 1),
    ]
    model = _model(nodes, inits)
    out, report = tile_point_max(model)
    assert report.rewritten == {"M2": 16}
    assert "Shape" not in _ops(out) and "Reshape" not in _ops(out)  # pruned with the layer
    x = RNG.normal(size=(2, N, K)).astype(np.float32)
    np.testing.assert_allclose(_run(out, x)[0], _run(model, x)[0], rtol=1e-6, atol=1e-6)
    # long_max afterwards splits each tile's max over 64 points no further (< 256): unchanged
    again, lm = split_long_max(out)
    assert lm.rewritten == {} and _ops(again) == _ops(out)


def test_the_exports_stages_of_16_are_taken_whole() -> None:
    # what the exporter writes since it runs split_long_max: the max as 4 x 16 x 16
    model = _model(*_layer())
    staged, first = split_long_max(model)
    assert first.rewritten == {"max": N}
    out, report = tile_point_max(staged)
    assert report.rewritten == {"y": 16}
    assert _ops(out).count("ReduceMax") == 16 and "Reshape" not in _ops(out)
    x = RNG.normal(size=(2, N, K)).astype(np.float32)
    np.testing.assert_allclose(_run(out, x)[0], _run(model, x)[0], rtol=1e-6, atol=1e-6)


def _bn_params() -> list[onnx.TensorProto]:
    return [_f32(n, RNG.uniform(0.5, 1.5, size=C)) for n in ("g", "be", "mu", "var")]


def test_an_unfolded_batchnorm_between_the_exporters_reshapes_is_tiled_too() -> None:
    # torch.onnx's BatchNorm1d on (B, N, C): Reshape to (B * N, C), BN, Reshape back by the
    # MatMul output's own Shape; per tile it is written the same way
    nodes = [
        helper.make_node("MatMul", ["x", "W"], ["m"], name="mm"),
        helper.make_node("Shape", ["m"], ["m_shape"], name="shape"),
        helper.make_node("Reshape", ["m", "flat"], ["m2"], name="flatten"),
        helper.make_node("BatchNormalization", ["m2", "g", "be", "mu", "var"], ["n"], name="bn"),
        helper.make_node("Reshape", ["n", "m_shape"], ["n3"], name="unflatten"),
        helper.make_node("Relu", ["n3"], ["r"], name="relu"),
        helper.make_node("ReduceMax", ["r", "ax"], ["y"], keepdims=0, name="max"),
    ]
    inits = [_f32("W", RNG.normal(size=(K, C))), _i64("flat", -1, C), _i64("ax", 1)]
    model = _model(nodes, [*inits, *_bn_params()])
    out, report = tile_point_max(model, tiles=4)
    assert report.rewritten == {"max": 4}
    assert _ops(out).count("BatchNormalization") == 4 and "Shape" not in _ops(out)
    x = RNG.normal(size=(2, N, K)).astype(np.float32)
    gamma, beta, mean, var = (_c(model, n) for n in ("g", "be", "mu", "var"))
    ref = np.maximum((x @ _c(model, "W") - mean) / np.sqrt(var + 1e-5) * gamma + beta, 0).max(
        axis=1
    )
    [want], [got] = _run(model, x), _run(out, x)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(got, ref, rtol=1e-5, atol=1e-5)


def _bn_on_points() -> onnx.ModelProto:
    # a BN straight on (B, N, C) normalises axis 1, the points: not row-wise
    nodes = [
        helper.make_node("MatMul", ["x", "W"], ["m"], name="mm"),
        helper.make_node("BatchNormalization", ["m", "g", "be", "mu", "var"], ["n"], name="bn"),
        helper.make_node("Relu", ["n"], ["r"], name="relu"),
        helper.make_node("ReduceMax", ["r", "ax"], ["y"], keepdims=0, name="max"),
    ]
    inits = [_f32("W", RNG.normal(size=(K, C))), _i64("ax", 1)]
    return _model(
        nodes, [*inits, *[_f32(n, RNG.uniform(0.5, 1.5, size=N)) for n in ("g", "be", "mu", "var")]]
    )


def _bn_layer() -> tuple[list, list]:
    nodes = [
        helper.make_node("MatMul", ["x", "W"], ["m"], name="mm"),
        helper.make_node("Transpose", ["m"], ["t"], perm=[0, 2, 1], name="tr"),
        helper.make_node("BatchNormalization", ["t", "g", "be", "mu", "var"], ["n"], name="bn"),
        helper.make_node("Transpose", ["n"], ["n2"], perm=[0, 2, 1], name="tr2"),
        helper.make_node("Relu", ["n2"], ["r"], name="relu"),
        helper.make_node("ReduceMax", ["r", "ax"], ["y"], keepdims=0, name="max"),
    ]
    return nodes, [_f32("W", RNG.normal(size=(K, C))), *_bn_params(), _i64("ax", 1)]


def _graph_output_mid() -> onnx.ModelProto:
    return _model(*_layer(), outputs=("y", "a"))  # the Add's output is a graph output


def _read_elsewhere() -> onnx.ModelProto:
    nodes, inits = _layer()
    nodes.append(helper.make_node("Neg", ["a"], ["z"], name="neg"))  # another reader of the Add
    return _model(nodes, inits, outputs=("y", "z"))


def _shape_used_beyond() -> onnx.ModelProto:
    nodes, inits = _layer(scale=False)
    nodes.insert(1, helper.make_node("Shape", ["m"], ["ms"], name="shape"))
    return _model(nodes, inits, outputs=("y", "ms"))


def _rank_raised() -> onnx.ModelProto:
    # the Add broadcasts (B, N, C) to (1, B, N, C) and a Reshape takes it back to rank 3
    nodes, inits = _layer(bias_shape=(1, 1, 1, C), scale=False)
    nodes.insert(2, helper.make_node("Reshape", ["a", "back"], ["a3"], name="back"))
    nodes[3].input[0] = "a3"
    return _model(nodes, [*inits, _i64("back", -1, N, C)])


def _weight_computed() -> onnx.ModelProto:
    nodes, inits = _layer()
    nodes.insert(0, helper.make_node("Neg", ["W"], ["Wn"], name="neg"))
    nodes[1].input[1] = "Wn"
    return _model(nodes, inits)


@pytest.mark.parametrize(
    ("model", "why"),
    [
        (_model(*_layer(), points=256), "fewer than 1024"),  # the attention's 256 centroids
        (_model(*_layer(bias_shape=(N, 1))), "is not per channel"),  # a constant per point
        (_rank_raised(), "rank 4 > 3"),  # a tile would become rank 4
        (_model(*_bn_layer()), "Transpose is not a row-wise op"),  # BN between Transposes
        (_bn_on_points(), "not on (rows, 24)"),
        (_graph_output_mid(), "is a graph output"),
        (_read_elsewhere(), "also read by Neg"),
        (_shape_used_beyond(), "used beyond the layer"),
        (_weight_computed(), "computed at run time"),
    ],
    ids=[
        "short",
        "per-point-constant",
        "rank-4-constant",
        "batchnorm-transposed",
        "batchnorm-on-points",
        "graph-output",
        "read-elsewhere",
        "shape-kept",
        "weight",
    ],
)
def test_what_cannot_be_proven_is_left_alone(model, why) -> None:
    out, report = tile_point_max(model)
    assert report.rewritten == {}
    assert why in next(iter(report.skipped.values())), report.skipped
    assert _ops(out) == _ops(model)


def test_tiles_must_divide_the_points() -> None:
    out, report = tile_point_max(_model(*_layer()), tiles=3)
    assert report.rewritten == {} and "do not split into 3" in report.skipped["max"]
    with pytest.raises(ValueError, match="tiles"):
        tile_point_max(_model(*_layer()), tiles=1)


# the shipped demo model


def test_demo_model_tiles_both_t_nets(demo_batch, run_graph) -> None:
    model = onnx.load(str(DEMO_MODEL))
    # the file as stored, its BNs between the exporter's Reshapes: ONNX Runtime fuses the
    # layers differently when tiled, within what its own optimisations move (9.8e-4 measured
    # between ORT_DISABLE_ALL and ORT_ENABLE_ALL on these clouds)
    unfolded, report = tile_point_max(model)
    assert len(report.rewritten) == 2
    want, got = run_graph(model, demo_batch), run_graph(unfolded, demo_batch)
    assert np.abs(got[0] - want[0]).max() < 1e-3 and np.abs(got[1] - want[1]).max() < 1e-3
    assert (got[0] * want[0]).sum(axis=1).min() > 0.99999
    folded, _ = fold_batchnorm(model)
    out, report = tile_point_max(folded)
    assert report.rewritten == {
        "/backbone/input_tnet/ReduceMax/split/M2": 16,
        "/backbone/feature_tnet/ReduceMax/split/M2": 16,
    }
    assert "fewer than 1024" in report.skipped["/attention/ReduceMax_3"]
    for batch in (demo_batch, {k: v[:1] for k, v in demo_batch.items()}):
        want, got = run_graph(folded, batch), run_graph(out, batch)
        np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-6)
        np.testing.assert_allclose(got[1], want[1], rtol=0, atol=1e-6)


@pytest.mark.slow  # over 40 s on CI's 2 cores; -m slow runs it (bench/RESULTS.md, "The suite")
def test_openvino_serves_the_tiled_graph_after_the_gate() -> None:
    e = Engine(
        DEMO_MODEL,
        threads=1,
        engine="openvino",
        precision="fp32",
        fold_bn=True,
        long_max=True,
        tile_max=True,
    )
    assert e.tile_max_engines == TILE_MAX_ENGINES == ("openvino",)
    assert (e.engine_name, e.rewrite) == ("openvino", f"{FOLD_BN_TAG}+{TILE_MAX_TAG}")
    [cand] = e.candidates
    assert cand.passed and cand.rewrite == e.rewrite and cand.cosine_min > 0.9999
    info = e.engine_info()["rewrite"]
    assert info["tile_max"] == ["openvino"] and info["tiled_max_pools"] == 2
    assert e.session is not None  # ORT (long_max only) stays the fallback and the reference
    plain = Engine(DEMO_MODEL, threads=1, engine="openvino", precision="fp32", fold_bn=True)
    assert plain.rewrite == FOLD_BN_TAG
    clouds = gate_clouds(e.num_points)[:4]
    a, b = e.embed(clouds), plain.embed(clouds)
    np.testing.assert_allclose(a.descriptors, b.descriptors, rtol=0, atol=1e-5)
    np.testing.assert_allclose(a.attention, b.attention, rtol=0, atol=1e-5)
    # asked for ONNX Runtime too (not the default: gated, as it is not bit-identical there)
    ort_too = Engine(DEMO_MODEL, threads=1, warmup=False, long_max=True, tile_max=("onnxruntime",))
    assert ort_too.rewrite == f"{TILE_MAX_TAG}+{LONG_MAX_TAG}"
    [cand] = ort_too.candidates
    assert cand.engine == "onnxruntime" and cand.passed and cand.cosine_min > 0.99999
    assert ort_too.engine_info()["rewrite"]["tiled_max_pools"] == 2
    with pytest.raises(ValueError, match="tile_max"):
        Engine(DEMO_MODEL, threads=1, warmup=False, tile_max=("tensorrt",))
