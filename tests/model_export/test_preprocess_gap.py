"""bench.learning.preprocess_gap runs end to end on a small town (figures: LEARNING.md)."""

from __future__ import annotations

import json

from bench.learning.preprocess_gap import main


def test_preprocess_gap_reports_every_comparison(tiny_model, capsys) -> None:
    model = tiny_model
    main(["--onnx", str(model), "--size", "small", "--sweeps", "3", "--every", "3"])
    out = json.loads(capsys.readouterr().out)
    assert out["sweeps"] == 3
    for key in ("two_preparations_of_one_sweep", "one_preparation_two_sampling_seeds",
                "service_with_the_training_crop_circle", "the_next_sweep_3m_on"):  # fmt: skip
        assert out[key]["median"] >= 0.0
    assert 0 <= out["one_sweep_closer_than_any_other_place"] <= 3
