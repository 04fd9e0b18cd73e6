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


def write_check(model_path: Path = DEMO_DIR / "model.onnx", top_k: int = 3) -> dict:
    """check.json: the demo model's descriptors of the examples and their top matches in the map.

    A test recomputes both with the committed model, so a changed model, grouping or
    preprocessing that moves the demo's answers is caught.
    """
    import json

    from service.model.engine import Engine

    engine = Engine(model_path, threads=2)
    with np.load(DEMO_DIR / "demo_map.npz") as z:
        ids, clouds = z["ids"], z["clouds"].astype(np.float32)
    db = np.concatenate(
        [engine.embed(clouds[i : i + 16]).descriptors for i in range(0, len(clouds), 16)]
    )
    out = {"model_sha256": engine.sha, "top_k": top_k, "examples": {}}
    for path in sorted((DEMO_DIR / "examples").glob("*.bin")):
        q = np.fromfile(path, dtype=np.float64).reshape(-1, 3).astype(np.float32)
        emb = engine.embed(q[None])
        d = np.linalg.norm(db - emb.descriptors[0], axis=1)
        order = np.argsort(d, kind="stable")[:top_k]
        out["examples"][path.name] = {
            "descriptor": [round(float(v), 6) for v in emb.descriptors[0]],
            "top_ids": [str(ids[i]) for i in order],
            "top_distances": [round(float(d[i]), 5) for i in order],
        }
    (DEMO_DIR / "check.json").write_text(json.dumps(out, indent=1) + "\n")
    return {k: v["top_ids"][0] for k, v in out["examples"].items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", type=Path)
    ap.add_argument("--dataset", default="town")
    ap.add_argument("--map-run", default="run_00")
    ap.add_argument("--query-run", default="run_01")
    ap.add_argument("--examples", type=int, default=3)
    ap.add_argument("--check-only", action="store_true", help="Only rewrite check.json.")
    args = ap.parse_args()
    if not args.check_only:
        print(make_assets(args.root, args.dataset, args.map_run, args.query_run, args.examples))
    print(write_check())


if __name__ == "__main__":
    main()
