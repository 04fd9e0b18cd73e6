"""On-disk cache of the grouping inputs of training and evaluation clouds.

The grouping (FPS, ball query, 3-NN weights) depends only on xyz, so it is computed once per cloud
and stored as ``<cache_dir>/<key>.npz``, with ``key`` a hash of the submap file's bytes, the
grouping parameters and the point count. Rotating a cloud about the up axis keeps every pairwise
distance, so training rotates the cached ``points`` and reuses the cached indices (see
``tests/model_export/test_train.py`` for how often float rounding flips a near tie).

Indices are stored in the smallest unsigned type that holds them and widened to int64 on load.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import zipfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from service.errors import TooFewPoints
from service.pointcloud.grouping import GroupingParams, contract_names, group

logger = logging.getLogger(__name__)

CACHE_VERSION = "pcan-grouping-v1"
DEFAULT_CACHE_FOLDER = ".grouping_cache"
SUBSAMPLE_SEED = 0  # fixed subset when a cloud has more points than the network's N

CloudInputs = dict[str, NDArray]  # contract name -> one cloud's array (no batch axis)


def read_cloud(path: Path | str) -> NDArray[np.float32]:
    """A benchmark submap file -> float32 (M, 3) (the benchmark reader, with its checks)."""
    from model_export.benchmark import read_submap

    return read_submap(path)


def fit_indices(m: int, num_points: int) -> NDArray[np.int64]:
    """Which of M points fit_points keeps (sorted (num_points,)), so labels can follow them."""
    if m == num_points:
        return np.arange(m, dtype=np.int64)
    if m < num_points:
        raise TooFewPoints(f"cloud has {m} points, the network needs {num_points}")
    return np.sort(np.random.default_rng(SUBSAMPLE_SEED).choice(m, num_points, replace=False))


def fit_points(xyz: NDArray[np.float32], num_points: int) -> NDArray[np.float32]:
    """(M, 3) -> (num_points, 3): as is, or a fixed random subset (same subset for every M)."""
    if len(xyz) == num_points:
        return np.ascontiguousarray(xyz, dtype=np.float32)
    return np.ascontiguousarray(xyz[fit_indices(len(xyz), num_points)], dtype=np.float32)


def compute_inputs(
    xyz: NDArray[np.float32], params: GroupingParams, num_points: int
) -> CloudInputs:
    """Contract inputs of one cloud (M, 3): points (N, 3) and its grouping, int64 indices."""
    pts = fit_points(xyz, num_points)
    g = group(pts, params)
    out: CloudInputs = {"points": pts, "centroid_idx": g.centroid_idx}
    for i, idx in enumerate(g.group_idx):
        out[f"group_idx_r{i + 1}"] = idx
    out["interp_idx"] = g.interp_idx
    out["interp_weight"] = g.interp_weight
    return out


def _compact(inputs: CloudInputs, num_points: int) -> CloudInputs:
    """Indices narrowed to the smallest unsigned dtype holding num_points - 1."""
    itype = np.min_scalar_type(max(num_points - 1, 1))
    return {
        k: (v.astype(itype) if np.issubdtype(v.dtype, np.integer) else v) for k, v in inputs.items()
    }


@dataclass
class CacheStats:
    """Counts of one cache's look-ups since it was created."""

    hits: int = 0
    misses: int = 0
    corrupt: int = 0


class GroupingCache:
    """Grouping inputs per submap file, computed once and kept as one .npz per cloud."""

    def __init__(self, cache_dir: Path | str, params: GroupingParams, num_points: int) -> None:
        self.cache_dir = Path(cache_dir)
        self.params = params
        self.num_points = num_points
        self.names = contract_names(params)
        self.stats = CacheStats()
        self._keys: dict[tuple[str, int, int], str] = {}
        self._salt = json.dumps(
            {"version": CACHE_VERSION, "params": asdict(params), "num_points": num_points},
            sort_keys=True,
        ).encode()

    def key(self, path: Path | str) -> str:
        """Hash of the file's bytes and the grouping parameters (memoised per path+mtime+size)."""
        st = os.stat(path)
        memo = (str(path), st.st_mtime_ns, st.st_size)
        if memo not in self._keys:
            h = hashlib.sha256(self._salt)
            h.update(Path(path).read_bytes())
            self._keys[memo] = h.hexdigest()[:32]
        return self._keys[memo]

    def entry_path(self, path: Path | str) -> Path:
        """The cache file of a submap file."""
        return self.cache_dir / f"{self.key(path)}.npz"

    def _read(self, entry: Path) -> CloudInputs | None:
        """A cache file's inputs (int64 indices), or None when it is absent or unreadable."""
        try:
            with np.load(entry, allow_pickle=False) as z:
                out = {name: z[name] for name in self.names}
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
            logger.warning("grouping cache file %s is unreadable (%s): recomputing", entry, exc)
            self.stats.corrupt += 1
            return None
        if out["points"].shape != (self.num_points, 3):
            logger.warning("grouping cache file %s has the wrong shape: recomputing", entry)
            self.stats.corrupt += 1
            return None
        return {k: (v.astype(np.int64) if v.dtype.kind == "u" else v) for k, v in out.items()}

    def _write(self, entry: Path, inputs: CloudInputs) -> None:
        """Write atomically: temp file in the same folder, then rename."""
        self.cache_dir.mkdir(parents=True, exist_ok=True)
        tmp = entry.with_name(f".{entry.stem}.{os.getpid()}.tmp")
        with open(tmp, "wb") as f:
            np.savez(f, **_compact(inputs, self.num_points))
        os.replace(tmp, entry)

    def load(self, path: Path | str) -> CloudInputs:
        """Contract inputs of one submap file: from the cache, else computed and stored."""
        entry = self.entry_path(path)
        inputs = self._read(entry)
        if inputs is not None:
            self.stats.hits += 1
            return inputs
        self.stats.misses += 1
        inputs = compute_inputs(read_cloud(path), self.params, self.num_points)
        self._write(entry, inputs)
        return inputs

    def build(self, paths: Sequence[Path | str], *, workers: int = 0, progress: bool = True) -> int:
        """Compute every missing entry up front (``workers`` > 1: processes); returns how many."""
        missing = list(dict.fromkeys(str(p) for p in paths if not self.entry_path(p).is_file()))
        if not missing:
            return 0
        self.cache_dir.mkdir(parents=True, exist_ok=True)
        bar = tqdm(total=len(missing), desc="grouping cache", unit="cloud", disable=not progress)
        with bar:
            if workers > 1:
                ctx = get_context("fork")
                args = [(p, self.cache_dir, self.params, self.num_points) for p in missing]
                with ctx.Pool(workers) as pool:
                    for _ in pool.imap_unordered(_build_one, args, chunksize=4):
                        bar.update()
            else:
                for p in missing:
                    self._write(
                        self.entry_path(p),
                        compute_inputs(read_cloud(p), self.params, self.num_points),
                    )
                    bar.update()
        self.stats.misses += len(missing)
        logger.info("grouping cache %s: %d clouds computed", self.cache_dir, len(missing))
        return len(missing)


def _build_one(args: tuple[str, Path, GroupingParams, int]) -> None:
    """Worker: compute and store one entry."""
    path, cache_dir, params, num_points = args
    cache = GroupingCache(cache_dir, params, num_points)
    cache._write(cache.entry_path(path), compute_inputs(read_cloud(path), params, num_points))
