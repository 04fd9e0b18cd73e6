"""Cross-run recall on the real Oxford RobotCar submaps (../shared, CC BY-NC-SA 4.0)."""

from __future__ import annotations

import numpy as np
import pytest

from model_export.real_eval import (
    OXFORD_DIR,
    cross_run_recall,
    evaluate_real,
    handcrafted_embed,
    kitti_drive,
    main,
    paired_difference,
    rank_correlation,
)
from service.paths import KITTI_ODOMETRY


def test_cross_run_recall_by_hand() -> None:
    # run a: places at 0 m and 100 m; run b: queries at 5 m (true: a0) and 500 m (no true place)
    # and 98 m (true: a1). Descriptors put b@5 nearest a1 (a miss at 1, a hit at 2).
    runs = ("a", "a", "b", "b", "b")
    xy = np.array([[0, 0], [100, 0], [5, 0], [500, 0], [98, 0]], float)
    desc = np.array([[1, 0], [0, 1], [0.1, 0.9], [1, 1], [0, 1]], float)
    r = cross_run_recall(desc, runs, xy, top=2)
    # a <- b: 2 queries (b@5 miss then hit, b@98 hit); b <- a: a0 -> b@5 ... a1 -> b@98
    assert r["pairs"]["a<-b"]["queries"] == 2 and r["pairs"]["a<-b"]["recall@1"] == 0.5
    assert r["queries"] == 4
    assert r["recall@N"][1] == 1.0
    # by the nearest true match: 98<->100 are 2 m apart (both hit), 0<->5 are 5 m (both miss)
    assert r["by_offset"]["0-5 m"] == {"queries": 2, "recall@1": 1.0}
    assert r["by_offset"]["5-10 m"] == {"queries": 2, "recall@1": 0.0}
    assert r["by_offset"]["15-25 m"] == {"queries": 0, "recall@1": None}
    assert sum(r["hits@1"]) == 2 and len(r["hits@1"]) == 4  # per query, for paired comparisons


def test_paired_difference_counts_discordant_queries_and_brackets_the_difference() -> None:
    a = [1] * 30 + [0] * 10
    b = [1] * 24 + [0] * 16  # a wins 6 queries, b none
    d = paired_difference(a, b, n_boot=2000)
    assert (d["only_a"], d["only_b"], d["queries"]) == (6, 0, 40)
    assert d["difference"] == pytest.approx(0.15)
    assert 0.0 < d["ci95"][0] < 0.15 < d["ci95"][1] < 0.3
    same = paired_difference(a, a)  # identical hits: no spread at all
    assert same["difference"] == 0.0 and same["ci95"] == [0.0, 0.0]
    with pytest.raises(ValueError, match="equal"):
        paired_difference(a, b[:-1])
    assert rank_correlation([0, 1, 2, 3], [0, 0.1, 0.5, 0.9]) == pytest.approx(1.0)


@pytest.mark.skipif(not (KITTI_ODOMETRY / "sequences").is_dir(), reason="no shared KITTI scans")
def test_kitti_drive_orders_frames_by_distance_driven() -> None:
    rows = kitti_drive(handcrafted_embed("height-hist"))
    assert [r["frame"] for r in rows][:2] == ["000000", "000001"] and len(rows) == 6
    assert rows[0]["descriptor_distance"] == 0.0 and rows[0]["driven_m"] == 0.0
    driven = [r["driven_m"] for r in rows]
    assert driven == sorted(driven) and driven[-1] == pytest.approx(12.89, abs=0.05)  # SOURCE.md
    assert all(r["descriptor_distance"] >= 0 for r in rows)


@pytest.mark.skipif(not OXFORD_DIR.is_dir(), reason="shared Oxford RobotCar data not present")
def test_the_command_pairs_two_descriptors_on_the_same_queries(capsys) -> None:
    import json

    main(["--descriptor", "height-hist", "--against", "descriptor", "height-hist"])
    out = json.loads(capsys.readouterr().out)
    assert out["queries"] == 51 and out["against"]["queries"] == 51
    assert out["against"]["difference"] == 0.0  # the same descriptor against itself


@pytest.mark.skipif(not OXFORD_DIR.is_dir(), reason="shared Oxford RobotCar data not present")
def test_real_oxford_queries_both_ways_and_a_handcrafted_descriptor_beats_chance() -> None:
    r = evaluate_real(handcrafted_embed("height-hist"))
    assert r["queries"] == 51  # 26 + 25 queries with a true place < 25 m in the other run
    # chance of a hit at rank 1 is about 1-3 true places in 34-35: well under 10 %
    assert 0.3 < r["recall@1"] <= r["recall@5"] <= 1.0
