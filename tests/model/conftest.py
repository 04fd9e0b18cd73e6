"""Shared fixtures of the model tests: one tiny exported PCAN per session."""

from __future__ import annotations

from pathlib import Path

import pytest

TINY_N, TINY_S = 1024, 64


@pytest.fixture(scope="session")
def tiny_onnx(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny random BN-calibrated PCAN exported with its manifest (N=1024, S=64)."""
    from support.tiny import export_tiny_model

    return export_tiny_model(
        tmp_path_factory.mktemp("tiny"), num_points=TINY_N, num_centroids=TINY_S
    )


@pytest.fixture(scope="session")
def tiny_torch():
    """The torch model that tiny_onnx was exported from (same seed, same BN statistics)."""
    from support.tiny import tiny_model

    return tiny_model(TINY_N, TINY_S)


@pytest.fixture(scope="session")
def demo_batch() -> dict:
    """The contract inputs of the shipped example clouds for the demo model (a batch of all)."""
    import numpy as np

    from service.model.engine import gate_clouds, grouping_params_from
    from service.model.manifest import load_manifest
    from service.pointcloud.grouping import group_batch
    from service.settings import DEMO_MODEL

    manifest = load_manifest(DEMO_MODEL)
    clouds = gate_clouds(manifest.num_points)
    return group_batch(np.ascontiguousarray(clouds), grouping_params_from(manifest))


@pytest.fixture(scope="session")
def run_graph():
    """(an in-memory ONNX model, feeds) -> [descriptor, attention] on ONNX Runtime, 1 thread."""
    import onnxruntime as ort

    def run(model, feeds: dict) -> list:
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        sess = ort.InferenceSession(
            model.SerializeToString(), opts, providers=["CPUExecutionProvider"]
        )
        return sess.run(["descriptor", "attention"], feeds)

    return run
