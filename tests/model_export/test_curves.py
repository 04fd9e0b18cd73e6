"""Learning-curve pictures: the targets against steps from device_train's results.json."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.learning.curves import main, read_scores

S8 = Path(__file__).parents[2] / "bench" / "learning" / "s8_cpu_gpu_recipe_oxseason_120steps.json"


def _results(tmp_path: Path, name: str, scores: list[dict], steps: int) -> Path:
    point = {"fresh_town": {"ar1": 30.0, "ar5": 60.0}, "oxford": {"recall@1": 0.7}}
    res = {"config": {"variant": name}, "untrained": point, "scores": scores, "steps": steps}
    res["trained"] = {"fresh_town": {"ar1": 45.0, "ar5": 70.0}, "oxford": {"recall@1": 0.75}}
    path = tmp_path / name / "results.json"
    path.parent.mkdir()
    path.write_text(json.dumps(res))
    return path


def test_scores_run_from_untrained_through_mid_run_to_trained(tmp_path: Path) -> None:
    mid = {"step": 60, "fresh_town": {"ar1": 40.0, "ar5": 65.0}, "oxford": {"recall@1": 0.72}}
    points = read_scores(_results(tmp_path, "pcan", [mid], steps=130))
    assert [p["step"] for p in points] == [0, 60, 130]
    assert [p["fresh_town"]["ar1"] for p in points] == [30.0, 40.0, 45.0]


def test_a_score_at_the_last_step_is_not_drawn_twice(tmp_path: Path) -> None:
    last = {"step": 120, "fresh_town": {"ar1": 44.0, "ar5": 70.0}, "oxford": {"recall@1": 0.7}}
    points = read_scores(_results(tmp_path, "pcan", [last], steps=120))
    assert [p["step"] for p in points] == [0, 120]


def test_a_real_run_without_mid_run_scores_is_two_points() -> None:
    points = read_scores(S8)
    assert [p["step"] for p in points] == [0, 120]
    assert points[0]["fresh_town"]["ar1"] == pytest.approx(32.57, abs=0.01)


def test_the_cli_draws_a_png_and_refuses_mixed_inputs(tmp_path: Path, capsys) -> None:
    a = _results(tmp_path, "pcan", [], steps=10)
    b = _results(tmp_path, "pointnetvlad", [], steps=10)
    out = tmp_path / "scores.png"
    main([str(a), str(b), "--out", str(out)])
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    with pytest.raises(SystemExit) as err:
        main([str(a), str(tmp_path), "--out", str(out)])
    assert err.value.code == 2 and "not both" in capsys.readouterr().err


def test_targets_follow_the_issue() -> None:
    from bench.learning.curves import target

    assert target("fresh_town", "ar1", 32.6) == pytest.approx(47.6)
    assert target("oxford", "recall@1", 72.5) == 82.5
    assert target("oxford", "recall@1", 60.0) == 80.0
    assert target("fresh_town", "ar5", 60.0) is None


def test_a_curve_with_a_fresh_town_gets_its_panel(tmp_path: Path) -> None:
    """curve.jsonl points that carry fresh_ar@1 add a fifth panel (the figure is wider)."""
    import struct

    from bench.learning.curves import plot_curves

    def run(name: str, fresh: bool) -> Path:
        folder = tmp_path / name
        folder.mkdir()
        lines = []
        for step, loss in ((0, None), (80, 2.5), (160, 2.4)):
            p = {"global_step": step, "loss": loss, "train_recall@1": 0.1, "eval_ar@1": 13.0}
            p |= {"fresh_ar@1": 11.0 + step / 80} if fresh else {}
            lines.append(json.dumps(p))
        (folder / "curve.jsonl").write_text("\n".join(lines) + "\n")
        return folder

    def width(png: Path) -> int:
        return struct.unpack(">I", png.read_bytes()[16:20])[0]

    four = plot_curves([run("plain", False)], tmp_path / "four.png")
    five = plot_curves([run("fresh", True), run("plain2", False)], tmp_path / "five.png")
    assert width(five) == pytest.approx(width(four) * 5 / 4, abs=2)
