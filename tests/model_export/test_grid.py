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


def test_grid_height_floor_scores_each_model_twice(tiny_model: Path, tmp_path: Path) -> None:
    out = tmp_path / "grid.json"
    argv = ["--model", f"a={tiny_model}", "--size", "small", "--runs", "2", "--out", str(out)]
    argv += ["--cells", "spinning/default/0", "--data", str(tmp_path / "data")]
    main([*argv, "--height-std-min", "0.06"])
    res = json.loads(out.read_text())
    (cell,) = res["cells"]
    assert res["height_std_min"] == 0.06 and set(cell) >= {"a", "a+h"}
    assert len(cell["a"]["pair_ar1"]) == len(cell["a+h"]["pair_ar1"]) == 2
    with pytest.raises(SystemExit, match="height-std-min"):
        main([*argv, "--model", f"c={tmp_path / 'x.pt'}", "--height-std-min", "0.06"])
