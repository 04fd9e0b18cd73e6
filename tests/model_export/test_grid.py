"""bench.learning.grid: every model on the same fresh towns, one row per cell."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.learning.grid import cells, main


def test_cells_are_named_sensor_style_seasons() -> None:
    assert len(cells(None)) == 8
    assert cells("spinning/oxlike/0.8") == [("spinning", "oxlike", 0.8)]
    with pytest.raises(SystemExit, match="unknown cell"):
        cells("lidar/default/0")


def test_grid_scores_every_model_on_the_same_town(tiny_model: Path, tmp_path: Path, capsys) -> None:
    model = tiny_model
    out = tmp_path / "grid.json"
    argv = ["--model", f"a={model}", "--model", f"b={model}", "--size", "small", "--runs", "2"]
    argv += ["--cells", "spinning/default/0", "--data", str(tmp_path / "data"), "--out", str(out)]
    main(argv)
    res = json.loads(out.read_text())
    (cell,) = res["cells"]
    assert cell["a"] == cell["b"] and cell["a"]["pairs"] == 2  # the same model, the same town
    assert 0.0 <= cell["a"]["ar1"] <= cell["a"]["ar5"] <= 100.0
    assert "| spinning | default | 0 |" in capsys.readouterr().out
    main(argv)  # the town is cached: generated once
    assert len(list((tmp_path / "data").iterdir())) == 1
