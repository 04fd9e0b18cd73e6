"""bench.learning.domain_stats: the surface shares and spreads it reports mean what they say."""

from __future__ import annotations

import numpy as np

from bench.learning.domain_stats import cloud_stats, main, set_stats


def _plane(vertical: bool, n: int = 2000, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(-0.5, 0.5, (2, n))
    noise = rng.normal(0, 0.002, n)
    return np.stack([a, noise, b] if vertical else [a, b, noise], axis=1)


def test_a_wall_is_all_wall_and_a_floor_all_flat():
    wall, floor = cloud_stats(_plane(True)), cloud_stats(_plane(False))
    assert wall["wall_share"] > 0.95 and wall["flat_share"] < 0.05
    assert floor["flat_share"] > 0.95 and floor["wall_share"] < 0.05
    assert wall["z_std"] > 10 * floor["z_std"]  # the wall stands up, the floor lies flat
    both = set_stats([_plane(True), _plane(False, seed=1)])
    assert both["clouds"] == 2
    assert abs(both["wall_share"] - (wall["wall_share"] + floor["wall_share"]) / 2) < 0.02


def test_command_line_compares_a_town_with_the_real_submaps(tmp_path, capsys):
    from model_export.synth import generate

    generate(tmp_path, runs=2, seed=3, size="small", workers=1, plot=False, sensor="pushbroom")
    png = tmp_path / "look.png"
    main([str(tmp_path), "--count", "4", "--png", str(png)])
    lines = capsys.readouterr().out.splitlines()
    assert lines[2].startswith("| oxford (real) | 4 |") and lines[3].startswith(
        f"| {tmp_path.name} |"
    )
    assert png.stat().st_size > 10_000
