"""Attention report on a labelled toy benchmark with a real (tiny) exported model."""

from __future__ import annotations

import json
from pathlib import Path

from model_export.attention_report import attention_report, onnx_attention
from support.toybench import make_toy_benchmark


def test_attention_report_tables_and_pictures(tiny_model: Path, tmp_path: Path) -> None:
    model = tiny_model
    root = make_toy_benchmark(tmp_path / "bench", runs=2, n=4, with_train=False, with_labels=True)
    table = attention_report(
        root, "toy", onnx_attention(model, 1), tmp_path / "out", count=5, pictures=2
    )
    assert table["submaps"] == 5
    shares = [row["share_of_points"] for row in table["by_class"].values()]
    assert abs(sum(shares) - 1.0) < 1e-9
    for row in table["by_class"].values():
        if row["mean_attention"] is not None:
            assert 0.0 < row["mean_attention"] < 1.0
    assert len(list((tmp_path / "out").glob("attention_*.png"))) == 2
    assert json.loads((tmp_path / "out" / "attention_by_class.json").read_text()) == table
    assert "| all |" in (tmp_path / "out" / "attention_by_class.md").read_text()
