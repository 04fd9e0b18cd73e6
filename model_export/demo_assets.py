"""Make the demo map and query examples shipped beside the demo model (service/model/demo/).

``python -m model_export.demo_assets data/synth_medium --dataset town --map-run run_00
--query-run run_01`` writes

- ``demo_map.npz``: every evaluation submap of ``--map-run`` (prepared clouds as float16, ids,
  recorded positions), ingested by ``pcan serve --demo`` at first start;
- ``examples/<query-run>_<timestamp>.bin``: a few submaps of another traversal at places the map
  covers (PointNetVLAD .bin), with ``examples/README.md`` naming the expected nearest submap.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from model_export.benchmark import load_run, read_submap

DEMO_DIR = Path(__file__).resolve().parents[1] / "service" / "model" / "demo"


def make_assets(
    root: Path, dataset: str, map_run: str, query_run: str, n_examples: int = 3, seed: int = 0
) -> dict:
    """Write demo_map.npz and examples/; returns what was written."""
    maps = load_run(root, dataset, map_run, "eval")
    clouds = np.stack([read_submap(s.path) for s in maps]).astype(np.float16)
    ids = np.array([f"{map_run}_{s.timestamp}" for s in maps])
    DEMO_DIR.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        DEMO_DIR / "demo_map.npz",
        ids=ids,
        clouds=clouds,
        northing=np.array([s.northing for s in maps]),
        easting=np.array([s.easting for s in maps]),
        run=np.array(f"{dataset}-{map_run}"),
    )
    queries = load_run(root, dataset, query_run, "eval")
    xy = np.array([(s.northing, s.easting) for s in maps])
    rng = np.random.default_rng(seed)
    ex_dir = DEMO_DIR / "examples"
    ex_dir.mkdir(exist_ok=True)
    for old in ex_dir.glob("*.bin"):
        old.unlink()
    lines = [
        "# Demo query examples",
        "",
        f"Submaps of traversal `{query_run}` of the synthetic town `{dataset}` (seed in the model",
        f"manifest), at places the demo map (traversal `{map_run}`) covers. PointNetVLAD `.bin`",
        "(float64, 4096 x 3). Query one with:",
        "",
        "```bash",
        "curl -s -F file=@service/model/demo/examples/FILE.bin -F format=pnv-bin \\",
        "  http://127.0.0.1:8000/v1/query | python -m json.tool | head -30",
        "```",
        "",
        "| file | recorded position (N, E) | nearest map submap by position | metres |",
        "|---|---|---|---|",
    ]
    picked = rng.choice(len(queries), size=min(n_examples, len(queries)), replace=False)
    for i in sorted(picked):
        q = queries[i]
        d = np.hypot(xy[:, 0] - q.northing, xy[:, 1] - q.easting)
        j = int(np.argmin(d))
        name = f"{query_run}_{q.timestamp}.bin"
        (ex_dir / name).write_bytes(Path(q.path).read_bytes())
        lines.append(f"| {name} | {q.northing:.1f}, {q.easting:.1f} | {ids[j]} | {d[j]:.1f} |")
    (ex_dir / "README.md").write_text("\n".join(lines) + "\n")
    return {"map_submaps": len(maps), "examples": len(picked)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", type=Path)
    ap.add_argument("--dataset", default="town")
    ap.add_argument("--map-run", default="run_00")
    ap.add_argument("--query-run", default="run_01")
    ap.add_argument("--examples", type=int, default=3)
    args = ap.parse_args()
    print(make_assets(args.root, args.dataset, args.map_run, args.query_run, args.examples))


if __name__ == "__main__":
    main()
