"""Shared fixtures of the model tests: one tiny exported PCAN per session."""

from __future__ import annotations

from pathlib import Path

import pytest

TINY_N, TINY_S = 1024, 64


@pytest.fixture(scope="session")
def tiny_onnx(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny random BN-calibrated PCAN exported with its manifest (N=1024, S=64)."""
    from model_export.export import export_tiny_model

    return export_tiny_model(
        tmp_path_factory.mktemp("tiny"), num_points=TINY_N, num_centroids=TINY_S
    )


@pytest.fixture(scope="session")
def tiny_torch():
    """The torch model that tiny_onnx was exported from (same seed, same BN statistics)."""
    from model_export.export import tiny_model

    return tiny_model(TINY_N, TINY_S)
