"""Cross-run recall on the real Oxford RobotCar submaps (../shared, CC BY-NC-SA 4.0)."""

from __future__ import annotations

import numpy as np
import pytest

from model_export.real_eval import OXFORD_DIR, cross_run_recall, evaluate_real, handcrafted_embed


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


@pytest.mark.skipif(not OXFORD_DIR.is_dir(), reason="shared Oxford RobotCar data not present")
def test_real_oxford_queries_both_ways_and_a_handcrafted_descriptor_beats_chance() -> None:
    r = evaluate_real(handcrafted_embed("height-hist"))
    assert r["queries"] == 51  # 26 + 25 queries with a true place < 25 m in the other run
    # chance of a hit at rank 1 is about 1-3 true places in 34-35: well under 10 %
    assert 0.3 < r["recall@1"] <= r["recall@5"] <= 1.0
