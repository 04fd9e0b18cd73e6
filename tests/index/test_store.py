"""VectorStore: real faiss against brute-force argsort references on seeded unit vectors."""

from __future__ import annotations

import logging
import threading
from pathlib import Path

import faiss
import numpy as np
import pytest

from service.errors import InvalidInput
from service.index.store import CheckpointError, VectorStore, ivf_nlist
from service.settings import IndexSettings

log = logging.getLogger(__name__)

D = 32
FAST_HNSW = {"hnsw_m": 16, "ef_construction": 40, "ef_search": 64}
KINDS = ["flat", "hnsw", "ivf"]


def make(kind: str, **kwargs: object) -> VectorStore:
    """A store; HNSW built cheaply where recall is not what the test measures."""
    return VectorStore(D, kind, **({**FAST_HNSW, **kwargs} if kind == "hnsw" else kwargs))


def unit(rng: np.random.Generator, n: int, d: int = D) -> np.ndarray:
    x = rng.normal(size=(n, d)).astype(np.float32)
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def brute(
    base: np.ndarray, ids: np.ndarray, q: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """Reference top-k by inner product: (L2 distances (Q, k), ids (Q, k))."""
    ip = q.astype(np.float64) @ base.astype(np.float64).T
    order = np.argsort(-ip, axis=1, kind="stable")[:, :k]
    top = np.take_along_axis(ip, order, axis=1)
    return np.sqrt(np.maximum(2 - 2 * top, 0)), ids[order]


@pytest.fixture
def data() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    base = unit(rng, 2000)
    ids = rng.choice(10**6, size=2000, replace=False).astype(np.int64)
    return ids, base, unit(rng, 50)


def test_flat_matches_brute_force(data) -> None:
    ids, base, q = data
    store = VectorStore(D, "flat")
    store.add(ids, base * 3.0)  # normalised on the way in
    assert store.ntotal == 2000 and store.kind == "flat"
    dist, got = store.search(q, 10)
    ref_d, ref_i = brute(base, ids, q, 10)
    np.testing.assert_array_equal(got, ref_i)
    np.testing.assert_allclose(dist, ref_d, atol=1e-3)
    assert dist.dtype == np.float32 and got.dtype == np.int64 and dist.shape == (50, 10)
    d1, i1 = store.search(q[0], 3)  # a single (D,) query
    assert i1.shape == (1, 3) and (i1[0] == ref_i[0, :3]).all()
    self_d, self_i = store.search(base[:20], 1)
    assert (self_i[:, 0] == ids[:20]).all() and (self_d < 1e-3).all()
    np.testing.assert_array_equal(np.sort(ids), store.ids())


@pytest.mark.parametrize("kind", KINDS)
def test_k_larger_than_ntotal_and_empty(kind: str) -> None:
    rng = np.random.default_rng(1)
    store = make(kind)
    dist, ids = store.search(unit(rng, 2), 4)
    assert (ids == -1).all() and np.isinf(dist).all()
    store.add(np.array([7, 9]), unit(rng, 2))
    dist, ids = store.search(unit(rng, 3), 5)
    assert (np.sort(ids[:, :2], axis=1) == [7, 9]).all()
    assert (ids[:, 2:] == -1).all() and np.isinf(dist[:, 2:]).all()
    assert np.isfinite(dist[:, :2]).all()


@pytest.mark.parametrize("kind", KINDS)
def test_remove(kind: str, data) -> None:
    ids, base, q = data
    store = make(kind, tombstone_fraction=0.5)
    store.add(ids, base)
    gone = ids[:100]
    assert store.remove(np.r_[gone, [10**7]]) == 100  # absent ids are ignored
    assert store.remove(gone) == 0
    assert store.ntotal == 1900
    _, got = store.search(base[:100], 5)
    assert not np.isin(got, gone).any()
    _, got = store.search(q, 10)
    ref_d, ref_i = brute(base[100:], ids[100:], q, 10)
    if kind == "flat":
        np.testing.assert_array_equal(got, ref_i)
    np.testing.assert_array_equal(store.ids(), np.sort(ids[100:]))


def test_hnsw_recall_and_tombstone_rebuild(data) -> None:
    ids, base, q = data
    store = VectorStore(D, "hnsw", hnsw_m=16, ef_construction=80, tombstone_fraction=0.2)
    store.add(ids, base)
    _, got = store.search(q, 10)
    _, ref = brute(base, ids, q, 10)
    recall = np.mean([len(set(a) & set(b)) / 10 for a, b in zip(got, ref, strict=True)])
    rng = np.random.default_rng(2)
    noisy = base[:200] + 0.02 * rng.normal(size=(200, D)).astype(np.float32)
    _, top1 = store.search(noisy, 1)
    recall1 = float(np.mean(top1[:, 0] == ids[:200]))
    log.info(
        "HNSW recall@10 (random queries) %.3f, recall@1 (near-duplicates) %.3f", recall, recall1
    )
    assert recall >= 0.9 and recall1 >= 0.98

    store.remove(ids[:300])  # 15%: tombstones, no rebuild yet
    assert store.n_tombstones == 300 and store.ntotal == 1700
    _, got = store.search(base[:300], 3)
    assert not np.isin(got, ids[:300]).any()
    store.remove(ids[300:500])  # 25% > 20%: rebuilt without tombstones
    assert store.n_tombstones == 0 and store.ntotal == 1500
    np.testing.assert_array_equal(store.ids(), np.sort(ids[500:]))
    # a tombstoned id can come back (reindex re-adds the same int id)
    store.remove(ids[500:501])
    store.add(ids[500:501], base[600:601])
    _, got = store.search(base[600:601], 2)
    assert set(got[0]) == {ids[500], ids[600]}
    assert store.ntotal == 1500


@pytest.mark.parametrize(
    ("kind", "subset_size"),
    [(kind, size) for kind in KINDS for size in (300, 1500)],
)
def test_subset_search_matches_brute_force_on_subset(kind: str, subset_size: int, data) -> None:
    ids, base, q = data
    store = make(kind, exact_subset_max=1000)
    store.add(ids, base)
    rng = np.random.default_rng(3)
    pick = rng.choice(2000, size=subset_size, replace=False)
    subset = np.r_[ids[pick], [10**7]]  # an id the store does not hold is ignored
    dist, got = store.search(q, 10, subset=subset)
    ref_d, ref_i = brute(base[pick], ids[pick], q, 10)
    if kind == "flat" or subset_size <= 1000:  # exact paths (flat: brute force or filtered scan)
        np.testing.assert_array_equal(got, ref_i)
        np.testing.assert_allclose(dist, ref_d, atol=1e-3)
    else:  # filtered HNSW graph search, filtered IVF lists
        recall = np.mean([len(set(a) & set(b)) / 10 for a, b in zip(got, ref_i, strict=True)])
        log.info("%s filtered-search recall@10 over a %d subset: %.3f", kind, subset_size, recall)
        assert recall >= 0.8
    assert np.isin(got, ids[pick]).all()
    dist, got = store.search(q[:2], 5, subset=ids[pick[:3]])
    assert (got[:, 3:] == -1).all() and np.isinf(dist[:, 3:]).all()
    _, got = store.search(q[:2], 5, subset=np.array([], dtype=np.int64))
    assert (got == -1).all()


@pytest.mark.parametrize("kind", KINDS)
def test_save_load_round_trip(kind: str, tmp_path: Path, data) -> None:
    ids, base, q = data
    store = make(kind, tombstone_fraction=0.5)
    store.add(ids, base)
    store.remove(ids[:50])
    store.extra = {"catalog_uuid": "u"}
    path = tmp_path / "v.faiss"
    store.save(path, generation=42)
    assert [p.name for p in tmp_path.iterdir()] == ["v.faiss"]  # no temp file left
    loaded, gen = VectorStore.load(path)
    assert gen == 42 and loaded.kind == kind and loaded.dim == D
    assert loaded.ntotal == store.ntotal and loaded.n_tombstones == store.n_tombstones
    assert loaded.extra == {"catalog_uuid": "u"}
    for a, b in zip(store.search(q, 10), loaded.search(q, 10), strict=True):
        np.testing.assert_array_equal(a, b)
    store.save(path, generation=43)  # overwrite in place
    assert VectorStore.load(path)[1] == 43


def test_configured_ef_search_applies_to_a_stored_hnsw_map(tmp_path: Path, data) -> None:
    """A map checkpointed under the old default breadth (128) searches with the configured one
    after a restart: efSearch is a search-time setting, not part of the stored graph."""
    ids, base, q = data
    # the default, in the settings and in the store
    assert IndexSettings().ef_search == VectorStore(D, "hnsw").ef_search == 256
    store = make("hnsw", ef_search=128)
    store.add(ids, base)
    path = tmp_path / "v.faiss"
    store.save(path, generation=1)
    assert VectorStore.load(path)[0].ef_search == 128  # the checkpoint's own, where not overridden
    loaded, _ = VectorStore.load(path, ef_search=256)
    assert loaded.ef_search == 256
    assert faiss.downcast_index(loaded._index.index).hnsw.efSearch == 256  # what faiss uses
    _, want = brute(base, ids, q, 1)
    assert (loaded.search(q, 1)[1] == want).mean() >= (store.search(q, 1)[1] == want).mean()


def test_load_rejects_bad_files(tmp_path: Path, data) -> None:
    ids, base, _ = data
    store = VectorStore(D)
    store.add(ids, base)
    path = tmp_path / "v.faiss"
    store.save(path, generation=1)
    raw = path.read_bytes()
    cases = {
        "missing": None,
        "truncated": raw[: len(raw) // 2],
        "flipped": raw[:-100] + bytes([raw[-100] ^ 0xFF]) + raw[-99:],
        "garbage": b"not a checkpoint at all",
        "empty": b"",
    }
    for name, content in cases.items():
        bad = tmp_path / f"{name}.faiss"
        if content is not None:
            bad.write_bytes(content)
        with pytest.raises(CheckpointError):
            VectorStore.load(bad)


def test_invalid_inputs() -> None:
    store = VectorStore(D)
    with pytest.raises(InvalidInput):
        store.add(np.array([1]), np.ones((1, D + 1), np.float32))
    with pytest.raises(InvalidInput):
        store.add(np.array([1, 2]), np.ones((1, D), np.float32))
    with pytest.raises(InvalidInput):
        store.add(np.array([1]), np.full((1, D), np.nan, np.float32))
    with pytest.raises(InvalidInput):
        store.add(np.array([-1]), np.ones((1, D), np.float32))
    with pytest.raises(InvalidInput):
        store.search(np.ones((1, D), np.float32), 0)
    with pytest.raises(InvalidInput):
        store.search(np.ones((1, D - 1), np.float32), 1)
    with pytest.raises(ValueError):
        VectorStore(D, "pq")
    with pytest.raises(ValueError):
        VectorStore(D, "ivf", ivf_nprobe=0)
    assert store.ntotal == 0


@pytest.mark.parametrize("kind", KINDS)
def test_concurrent_search_during_mutations(kind: str, data) -> None:
    ids, base, q = data
    store = make(kind, tombstone_fraction=0.1)
    store.add(ids[:1000], base[:1000])
    errors: list[BaseException] = []
    stop = threading.Event()

    def searcher() -> None:
        try:
            while not stop.is_set():
                _, got = store.search(q, 5)
                assert ((got >= 0) | (got == -1)).all()
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=searcher) for _ in range(3)]
    for t in threads:
        t.start()
    try:
        for start in range(1000, 2000, 50):
            store.add(ids[start : start + 50], base[start : start + 50])
            store.remove(ids[start - 1000 : start - 975])
    finally:
        stop.set()
        for t in threads:
            t.join()
    assert not errors
    assert store.ntotal == 2000 - 20 * 25


def test_ivf_lists_grow_with_the_map_and_find_revisits(data) -> None:
    ids, base, q = data
    store = VectorStore(D, "ivf", ivf_nprobe=8)
    store.add(ids[:50], base[:50])  # a small map: one list, so the search is exact
    assert store.ivf_lists == 1 == ivf_nlist(50)
    _, got = store.search(q, 10)
    np.testing.assert_array_equal(got, brute(base[:50], ids[:50], q, 10)[1])
    lists = [store.ivf_lists]
    for start in range(50, 2000, 50):  # grows one ingest at a time: retrained when 2x larger
        store.add(ids[start : start + 50], base[start : start + 50])
        lists.append(store.ivf_lists)
    assert lists == sorted(lists) and lists[-1] > 1 and len(set(lists)) >= 3
    assert store.ivf_trained_on >= 1000 and store.ivf_lists <= ivf_nlist(2000)
    rng = np.random.default_rng(5)
    noisy = base[:200] + 0.02 * rng.normal(size=(200, D)).astype(np.float32)
    _, top1 = store.search(noisy, 1)
    recall1 = float(np.mean(top1[:, 0] == ids[:200]))
    log.info("IVF %d lists, nprobe 8: recall@1 (near-duplicates) %.3f", store.ivf_lists, recall1)
    assert recall1 >= 0.98
    store.rebuild()  # retrained on every live vector
    assert store.ivf_lists == ivf_nlist(2000) and store.ivf_trained_on == 2000
    # the same vectors in the same order give the same lists (seeded k-means); a rebuild
    # trains on the live vectors in id order
    again = VectorStore(D, "ivf", ivf_nprobe=8)
    order = np.argsort(ids)
    again.add(ids[order], base[order])
    for a, b in zip(again.search(q, 5), store.search(q, 5), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(store.reconstruct(ids[:3]), base[:3], atol=1e-6)


def test_ivf_nlist_scale() -> None:
    assert [ivf_nlist(n) for n in (0, 1, 77, 78, 10_000)] == [1, 1, 1, 2, 256]
    assert ivf_nlist(100_000) == 1265 and ivf_nlist(1_000_000) == 4000


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("size", [1, 4, 5, 6, 15, 16, 17])
def test_subset_search_returns_exactly_the_subsets_top_k(kind: str, size: int) -> None:
    """The store's own test of ``_search_subset`` (an off-by-one there was caught only by the
    backend contract suite): subsets around k = 5 and around ``exact_subset_max`` = 16, each
    against brute force over the subset; fewer than k allowed ids pad with -1 / inf.
    Mutations killed: ``m = min(k, len(allowed)) - 1``; ``ip[:, : m - 1]``."""
    rng = np.random.default_rng(size)
    base = unit(rng, 200)
    ids = np.arange(1000, 1200, dtype=np.int64)
    store = make(kind, exact_subset_max=16)
    store.add(ids, base)
    subset = rng.choice(ids, size=size, replace=False)
    q = unit(rng, 3)
    k = 5
    dist, got = store.search(q, k, subset=subset)
    pick = np.isin(ids, subset)
    ref_d, ref_ids = brute(base[pick], ids[pick], q, min(k, size))
    n = min(k, size)
    if size <= 16 or kind == "flat":  # exact paths
        np.testing.assert_array_equal(got[:, :n], ref_ids)
        np.testing.assert_allclose(dist[:, :n], ref_d, atol=1e-4)
    else:  # the filtered HNSW / IVF walk: only subset ids, in order
        assert np.isin(got[got >= 0], subset).all()
        assert (np.diff(dist, axis=1) >= -1e-6).all()
    assert (got[:, n:] == -1).all() and np.isinf(dist[:, n:]).all()
    assert (got[:, :n] >= 0).all()
