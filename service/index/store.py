"""faiss vector store over L2-normalised descriptors: derived state, rebuilt from the catalog.

``flat`` is ``IndexIDMap2(IndexFlatIP)`` (exact, supports removal). ``hnsw`` is
``IndexIDMap2(IndexHNSWFlat)``: HNSW cannot remove ids, so removals become tombstones that searches
filter out, and the graph is rebuilt without them once they exceed ``tombstone_fraction``. ``ivf``
is ``IndexIVFFlat`` (inner product, ids stored in the lists, a hash table from id to list entry
for removal and reconstruction): ``ivf_nlist(n)`` lists, about 4 sqrt(n), trained by k-means on the
live vectors at the first add and again whenever the map has grown ``IVF_RETRAIN_GROWTH`` times
since (the new index is built beside the live one); a search probes ``ivf_nprobe`` lists.

Thread safety: searches and saves hold a shared lock and run concurrently (faiss releases the GIL);
in-place mutations hold the exclusive lock; a rebuild builds the new index off to the side and only
swaps it in under the exclusive lock.
"""

from __future__ import annotations

import json
import logging
import math
import os
import secrets
import stat
import struct
import threading
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO

import faiss
import numpy as np
from numpy.typing import NDArray

from service.errors import InvalidInput

log = logging.getLogger(__name__)

KINDS = ("flat", "hnsw", "ivf")
IVF_LISTS_PER_SQRT = 4.0  # nlist = 4 sqrt(n): bench.index_scale, recall@1 1.000 at 1e6 (4000 lists)
IVF_MIN_PER_LIST = 39  # faiss k-means wants at least this many training points per list
IVF_RETRAIN_GROWTH = 2.0  # retrain once the map holds this many times the training set
IVF_TRAIN_PER_LIST = 64  # k-means on at most this many sampled vectors per list
CHECKPOINT_MAGIC = b"PCANVS\x00\x01"
CHECKPOINT_PREFIX = struct.Struct("<8sQQI")  # magic, header length, payload length, payload crc32
FORMAT_VERSION = 1
# Bounds a checkpoint's header must respect before anything it claims is believed or allocated.
MAX_HEADER_BYTES = 256 << 20  # tombstones of a ~10^8-vector HNSW graph fit
_MAX_DIM = 1 << 16
_MAX_PARAM = 1 << 20  # hnsw_m, ef_search, ef_construction
_MAX_INT64 = (1 << 63) - 1
_CHUNK = 1 << 20


def ivf_nlist(n: int) -> int:
    """Inverted lists for a map of n vectors: 4 sqrt(n), at most n / 39, at least 1."""
    return max(1, min(round(IVF_LISTS_PER_SQRT * math.sqrt(max(n, 0))), n // IVF_MIN_PER_LIST))


class CheckpointError(Exception):
    """A checkpoint file is missing, truncated, corrupt or from an incompatible store."""


class _RWLock:
    """Many readers or one writer; a waiting writer blocks new readers."""

    def __init__(self) -> None:
        self._cond = threading.Condition(threading.Lock())
        self._readers = 0
        self._writer = False
        self._writers_waiting = 0

    @contextmanager
    def read(self) -> Iterator[None]:
        with self._cond:
            while self._writer or self._writers_waiting:
                self._cond.wait()
            self._readers += 1
        try:
            yield
        finally:
            with self._cond:
                self._readers -= 1
                if not self._readers:
                    self._cond.notify_all()

    @contextmanager
    def write(self) -> Iterator[None]:
        with self._cond:
            self._writers_waiting += 1
            while self._writer or self._readers:
                self._cond.wait()
            self._writers_waiting -= 1
            self._writer = True
        try:
            yield
        finally:
            with self._cond:
                self._writer = False
                self._cond.notify_all()


def fsync_dir(path: str | Path) -> None:
    """Flush a directory entry (after a rename) to disk; a no-op where unsupported."""
    try:
        fd = os.open(str(path), os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def l2_from_ip(ip: NDArray[np.float32]) -> NDArray[np.float32]:
    """L2 distance between unit vectors from their inner product: sqrt(max(2 - 2 ip, 0))."""
    ip64 = np.clip(np.asarray(ip, dtype=np.float64), -1.0, 1.0)
    return np.sqrt(np.maximum(2.0 - 2.0 * ip64, 0.0)).astype(np.float32)


class VectorStore:
    """Id-keyed faiss index of unit vectors; search returns L2 distances and -1 padded ids."""

    def __init__(
        self,
        dim: int = 256,
        kind: str = "flat",
        *,
        hnsw_m: int = 32,
        ef_search: int = 256,
        ef_construction: int = 200,
        ivf_nprobe: int = 32,
        threads: int = 1,
        tombstone_fraction: float = 0.2,
        exact_subset_max: int = 4096,
    ) -> None:
        if kind not in KINDS:
            raise ValueError(f"unknown vector store kind {kind!r}; choose one of {KINDS}")
        if dim <= 0 or threads <= 0:
            raise ValueError("dim and threads must be positive")
        self.dim = int(dim)
        self.kind = kind
        self.hnsw_m = int(hnsw_m)
        self.ef_search = int(ef_search)
        self.ef_construction = int(ef_construction)
        self.ivf_nprobe = int(ivf_nprobe)
        if self.ivf_nprobe < 1:
            raise ValueError("ivf_nprobe must be positive")
        self.threads = int(threads)
        self.tombstone_fraction = float(tombstone_fraction)
        self.exact_subset_max = int(exact_subset_max)
        self.extra: dict[str, Any] = {}  # caller metadata carried through save/load
        faiss.omp_set_num_threads(self.threads)
        self._rw = _RWLock()
        self._mutate = threading.Lock()  # serialises mutators (a rebuild runs outside _rw.write)
        self._index = self._new_index()
        self._tombstones: set[int] = set()
        self._ids_cache: NDArray[np.int64] | None = None
        self.ivf_trained_on = 0  # ivf: how many vectors the lists were trained on (0: untrained)

    def _new_index(self, train: NDArray[np.float32] | None = None) -> faiss.Index:
        """An empty index of this store's kind; ivf lists trained on ``train`` (n, D)."""
        if self.kind == "flat":
            return faiss.IndexIDMap2(faiss.IndexFlatIP(self.dim))
        if self.kind == "ivf":
            return self._new_ivf(np.zeros((0, self.dim), np.float32) if train is None else train)
        hnsw = faiss.IndexHNSWFlat(self.dim, self.hnsw_m, faiss.METRIC_INNER_PRODUCT)
        hnsw.hnsw.efConstruction = self.ef_construction
        hnsw.hnsw.efSearch = self.ef_search
        return faiss.IndexIDMap2(hnsw)

    def _new_ivf(self, train: NDArray[np.float32]) -> faiss.Index:
        nlist = ivf_nlist(len(train))
        quantizer = faiss.IndexFlatIP(self.dim)
        ivf = faiss.IndexIVFFlat(quantizer, self.dim, nlist, faiss.METRIC_INNER_PRODUCT)
        if nlist == 1:  # one list holds everything (small maps: exact); no k-means needed
            quantizer.add(np.zeros((1, self.dim), np.float32))
            ivf.is_trained = True
        else:
            ivf.cp.seed = 1234  # deterministic k-means (and sample) for the same vectors
            ivf.cp.max_points_per_centroid = IVF_TRAIN_PER_LIST  # bounds a retrain at 1e6
            ivf.train(train)
        ivf.set_direct_map_type(faiss.DirectMap.Hashtable)  # removal and reconstruct by id
        ivf.nprobe = min(self.ivf_nprobe, nlist)
        return ivf

    def _ivf_params(self, sel: faiss.IDSelector | None = None) -> faiss.SearchParametersIVF:
        params = faiss.SearchParametersIVF()
        params.nprobe = min(self.ivf_nprobe, int(self._index.nlist))
        if sel is not None:
            params.sel = sel
            params.referenced = sel  # SWIG does not own sel: keep it alive with params
        return params

    def _ivf_needs_training(self, n_after: int) -> bool:
        """Retrain at the first add, then when the map has grown enough to want more lists."""
        if self.kind != "ivf":
            return False
        if self.ivf_trained_on == 0:
            return True
        grown = n_after >= IVF_RETRAIN_GROWTH * self.ivf_trained_on
        return grown and ivf_nlist(n_after) > int(self._index.nlist)

    # --- properties -------------------------------------------------------------------------------
    @property
    def ntotal(self) -> int:
        """Number of live (searchable) vectors."""
        return int(self._index.ntotal) - len(self._tombstones)

    @property
    def ivf_lists(self) -> int | None:
        """ivf: the number of inverted lists now (None for the other kinds)."""
        return int(self._index.nlist) if self.kind == "ivf" else None

    @property
    def n_tombstones(self) -> int:
        """Removed vectors still inside an HNSW graph (always 0 for flat)."""
        return len(self._tombstones)

    def ids(self) -> NDArray[np.int64]:
        """Live ids (n,), ascending."""
        with self._rw.read():
            ids = self._all_ids()
            if self._tombstones:
                dead = np.fromiter(self._tombstones, dtype=np.int64)
                ids = ids[~np.isin(ids, dead)]
            return ids.copy()

    def _all_ids(self) -> NDArray[np.int64]:
        """Every id stored in the faiss index (tombstoned too), ascending; call under a lock."""
        if self._ids_cache is None:
            self._ids_cache = np.sort(_index_ids(self._index))
        return self._ids_cache

    def reconstruct(self, int_ids: NDArray[np.int64]) -> NDArray[np.float32]:
        """Stored (normalised) vectors (n, D) of live ids; KeyError names a missing one."""
        ids = _as_ids(int_ids)
        with self._rw.read():
            self._check_present(ids)
            if not len(ids):
                return np.zeros((0, self.dim), dtype=np.float32)
            return self._index.reconstruct_batch(ids)

    def _check_present(self, ids: NDArray[np.int64]) -> None:
        present = _sorted_contains(self._all_ids(), ids)
        for i, ok in zip(ids, present, strict=True):
            if not ok or int(i) in self._tombstones:
                raise KeyError(f"id {int(i)} is not in the vector store")

    # --- mutations --------------------------------------------------------------------------------
    def add(self, int_ids: NDArray[np.int64], vectors: NDArray[np.float32]) -> None:
        """Add vectors (n, D) under new ids (n,); vectors are L2-normalised on the way in."""
        ids = _as_ids(int_ids)
        vecs = self._prepare(vectors, n=len(ids))
        if not len(ids):
            return
        with self._mutate:
            if self._tombstones and not self._tombstones.isdisjoint(ids.tolist()):
                self._rebuild_locked()  # a tombstoned id comes back: purge the old copy first
            retrain = self._ivf_needs_training(self.ntotal + len(ids))
            if retrain or (self.kind == "hnsw" and len(ids) > max(1024, self._index.ntotal)):
                # a bulk add into HNSW is slow, IVF lists are retrained on the grown map: build
                # beside the live index (searches go on), swap when done
                live_ids, live_vecs = self._live_vectors()
                all_vecs = np.concatenate([live_vecs, vecs])
                fresh = self._new_index(all_vecs)
                fresh.add_with_ids(all_vecs, np.concatenate([live_ids, ids]))
                self._swap(fresh, trained_on=len(all_vecs))
                return
            with self._rw.write():
                self._index.add_with_ids(vecs, ids)
                self._ids_cache = None

    def remove(self, int_ids: NDArray[np.int64]) -> int:
        """Remove ids (absent ones are ignored); returns how many were removed."""
        ids = _as_ids(int_ids)
        if not len(ids):
            return 0
        with self._mutate:
            if self.kind in ("flat", "ivf"):
                # an IVF's id hash table removes by an explicit array of ids only
                sel = (
                    faiss.IDSelectorArray(ids) if self.kind == "ivf" else faiss.IDSelectorBatch(ids)
                )
                with self._rw.write():
                    n = int(self._index.remove_ids(sel))
                    self._ids_cache = None
                return n
            with self._rw.write():
                present = ids[_sorted_contains(self._all_ids(), ids)]
                new = set(present.tolist()) - self._tombstones
                self._tombstones |= new
            if len(self._tombstones) > self.tombstone_fraction * max(self._index.ntotal, 1):
                self._rebuild_locked()
            return len(new)

    def rebuild(self) -> None:
        """Rebuild the index from its live vectors (drops HNSW tombstones, retrains IVF lists)."""
        with self._mutate:
            self._rebuild_locked()

    def _rebuild_locked(self) -> None:
        live_ids, live_vecs = self._live_vectors()
        fresh = self._new_index(live_vecs)
        if len(live_ids):
            fresh.add_with_ids(live_vecs, live_ids)
        log.info(
            "rebuilt %s vector store: %d live, %d tombstones dropped",
            self.kind,
            len(live_ids),
            len(self._tombstones),
        )
        self._swap(fresh, trained_on=len(live_ids))

    def _live_vectors(self) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
        with self._rw.read():
            ids = self._all_ids()
            if self._tombstones:
                ids = ids[~np.isin(ids, np.fromiter(self._tombstones, dtype=np.int64))]
            if not len(ids):
                return ids.copy(), np.zeros((0, self.dim), dtype=np.float32)
            return ids.copy(), self._index.reconstruct_batch(ids)

    def _swap(self, fresh: faiss.Index, *, trained_on: int = 0) -> None:
        with self._rw.write():
            self._index = fresh
            self._tombstones = set()
            self._ids_cache = None
            if self.kind == "ivf":
                self.ivf_trained_on = trained_on

    def _prepare(self, vectors: NDArray[np.float32], *, n: int) -> NDArray[np.float32]:
        """Finite float32 (n, D) rows, copied and L2-normalised."""
        vecs = np.array(vectors, dtype=np.float32, copy=True, order="C")
        if vecs.ndim == 1 and n == 1:
            vecs = vecs[None]
        if vecs.shape != (n, self.dim):
            raise InvalidInput(
                f"vectors must have shape ({n}, {self.dim}), got {vecs.shape}", field="descriptor"
            )
        if not np.isfinite(vecs).all():
            raise InvalidInput("vectors contain NaN or infinite values", field="descriptor")
        if n and (np.linalg.norm(vecs, axis=1) == 0).any():
            raise InvalidInput("vectors must not be all zeros", field="descriptor")
        faiss.normalize_L2(vecs)
        return vecs

    # --- search -----------------------------------------------------------------------------------
    def search(
        self,
        queries: NDArray[np.float32],
        k: int,
        *,
        subset: NDArray[np.int64] | None = None,
    ) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
        """Top-k: L2 distances (Q, k) ascending and ids (Q, k), -1 (distance inf) where missing."""
        if not isinstance(k, int | np.integer) or k <= 0:
            raise InvalidInput(f"k must be a positive integer, got {k!r}", field="top_k")
        q = np.asarray(queries, dtype=np.float32)
        q = self._prepare(q, n=1 if q.ndim == 1 else q.shape[0])
        k = int(k)
        with self._rw.read():
            if subset is not None:
                ip, ids = self._search_subset(q, k, _as_ids(subset))
            elif self._index.ntotal == 0:  # an untrained IVF cannot search: nothing to find
                ip = np.full((q.shape[0], k), -np.inf, np.float32)
                ids = np.full((q.shape[0], k), -1, np.int64)
            elif self.kind == "hnsw":
                ip, ids = self._index.search(q, k, params=self._hnsw_params(None))
            elif self.kind == "ivf":
                ip, ids = self._index.search(q, k, params=self._ivf_params())
            else:
                ip, ids = self._index.search(q, k)
        dist = l2_from_ip(ip)
        dist[ids < 0] = np.inf
        return dist, ids.astype(np.int64, copy=False)

    def _hnsw_params(self, allowed: NDArray[np.int64] | None) -> faiss.SearchParametersHNSW:
        params = faiss.SearchParametersHNSW()
        params.efSearch = self.ef_search
        if allowed is not None:
            sel = faiss.IDSelectorBatch(allowed)
        elif self._tombstones:
            dead = faiss.IDSelectorBatch(np.fromiter(self._tombstones, dtype=np.int64))
            sel = faiss.IDSelectorNot(dead)
            sel.referenced = dead  # keep the inner selector alive as long as sel
        else:
            return params
        params.sel = sel
        params.referenced = sel  # SWIG does not own sel: keep it alive with params
        return params

    def _search_subset(
        self, q: NDArray[np.float32], k: int, subset: NDArray[np.int64]
    ) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
        """Search restricted to ``subset`` ids; exact except for large subsets of HNSW / IVF."""
        nq = q.shape[0]
        allowed = np.unique(subset)
        allowed = allowed[_sorted_contains(self._all_ids(), allowed)]
        if self._tombstones:
            allowed = allowed[~np.isin(allowed, np.fromiter(self._tombstones, dtype=np.int64))]
        if not len(allowed):
            return np.full((nq, k), -np.inf, dtype=np.float32), np.full((nq, k), -1, np.int64)
        if len(allowed) > self.exact_subset_max:
            if self.kind == "flat":
                sel = faiss.IDSelectorBatch(allowed)
                return self._index.search(q, k, params=faiss.SearchParameters(sel=sel))
            if self.kind == "ivf":  # the probed lists, filtered
                return self._index.search(
                    q, k, params=self._ivf_params(faiss.IDSelectorBatch(allowed))
                )
            return self._index.search(q, k, params=self._hnsw_params(allowed))
        # a small subset (the usual position prior): brute force over its vectors is exact and
        # cheaper than a filtered scan of the whole flat index or a filtered HNSW graph walk
        vecs = self._index.reconstruct_batch(allowed)
        m = min(k, len(allowed))
        # faiss.knn, not numpy matmul: OpenBLAS threads were ~100x slower here next to faiss's OMP
        top_ip, top = faiss.knn(q, vecs, m, metric=faiss.METRIC_INNER_PRODUCT)
        ip = np.full((nq, k), -np.inf, dtype=np.float32)
        ids = np.full((nq, k), -1, dtype=np.int64)
        ip[:, :m] = top_ip
        ids[:, :m] = allowed[top]
        return ip, ids

    # --- persistence ------------------------------------------------------------------------------
    def save(self, path: str | Path, *, generation: int) -> None:
        """Write a checkpoint atomically: temp file, fsync, rename, fsync of the directory."""
        path = Path(path)
        tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
        try:
            with self._rw.read(), open(tmp, "wb") as f:
                header = {
                    "format_version": FORMAT_VERSION,
                    "kind": self.kind,
                    "dim": self.dim,
                    "hnsw_m": self.hnsw_m,
                    "ef_search": self.ef_search,
                    "ef_construction": self.ef_construction,
                    "ivf_nprobe": self.ivf_nprobe,
                    "ivf_trained_on": self.ivf_trained_on,
                    "generation": int(generation),
                    "ntotal": self.ntotal,
                    "tombstones": sorted(self._tombstones),
                    "extra": self.extra,
                }
                raw = json.dumps(header).encode()
                if len(raw) > MAX_HEADER_BYTES:  # load would refuse it: fail here, not at start-up
                    raise ValueError(f"checkpoint header of {len(raw)} bytes is too large")
                f.write(CHECKPOINT_PREFIX.pack(CHECKPOINT_MAGIC, len(raw), 0, 0) + raw)
                sink = _CrcWriter(f)
                writer = faiss.PyCallbackIOWriter(sink.write)
                faiss.write_index(self._index, writer)
                del writer  # flushes its buffer into sink
                f.seek(0)
                f.write(CHECKPOINT_PREFIX.pack(CHECKPOINT_MAGIC, len(raw), sink.length, sink.crc))
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        fsync_dir(path.parent)

    @classmethod
    def load(
        cls, path: str | Path, *, threads: int = 1, **overrides: Any
    ) -> tuple[VectorStore, int]:
        """Read a checkpoint written by ``save``: (store, generation); CheckpointError if bad.

        The file is untrusted input: only a regular file is read (a FIFO or a device would block
        or never end), every header field is type- and range-checked, lengths must add up to the
        file size and the payload checksum is verified before faiss parses a byte of it. Any
        failure at all is a CheckpointError: the checkpoint is derived, the caller rebuilds.
        """
        path = Path(path)
        try:
            return cls._load(path, threads, overrides)
        except CheckpointError:
            raise
        except Exception as exc:  # MemoryError, faiss RuntimeError, ...: all mean "unreadable"
            raise CheckpointError(
                f"{path}: unreadable checkpoint ({type(exc).__name__}: {exc})"
            ) from exc

    @classmethod
    def _load(cls, path: Path, threads: int, overrides: dict[str, Any]) -> tuple[VectorStore, int]:
        with _open_regular(path) as f:
            size = os.fstat(f.fileno()).st_size
            magic, hlen, plen, crc = CHECKPOINT_PREFIX.unpack(
                _read_exact(f, CHECKPOINT_PREFIX.size)
            )
            if magic != CHECKPOINT_MAGIC:
                raise CheckpointError(f"{path}: not a vector store checkpoint")
            if hlen > MAX_HEADER_BYTES or CHECKPOINT_PREFIX.size + hlen + plen != size:
                raise CheckpointError(
                    f"{path}: header ({hlen}) and payload ({plen}) lengths do not add up to the "
                    f"file size ({size})"
                )
            header = _check_header(json.loads(_read_exact(f, hlen)), path)
            start = f.tell()
            if _crc_of(f, plen) != crc:
                raise CheckpointError(f"{path}: checksum mismatch (corrupt checkpoint)")
            f.seek(start)
            source = _LimitedReader(f, plen)  # faiss must not read past the payload
            reader = faiss.PyCallbackIOReader(source.read)
            index = faiss.read_index(reader)
            del reader
            if source.length != plen:
                raise CheckpointError(f"{path}: payload length does not match the index")
        params = {
            "hnsw_m": header["hnsw_m"],
            "ef_search": header["ef_search"],
            "ef_construction": header["ef_construction"],
            "ivf_nprobe": header["ivf_nprobe"],
            **overrides,
        }
        store = cls(header["dim"], header["kind"], threads=threads, **params)
        if store.kind == "ivf":
            inner = index if isinstance(index, faiss.IndexIVFFlat) else None
            if inner is not None and (
                inner.direct_map.type != faiss.DirectMap.Hashtable or not inner.is_trained
            ):
                inner = None
        else:
            inner_type = faiss.IndexFlat if store.kind == "flat" else faiss.IndexHNSWFlat
            inner = (
                faiss.downcast_index(index.index) if isinstance(index, faiss.IndexIDMap2) else None
            )
            inner = inner if isinstance(inner, inner_type) else None
        if inner is None or inner.metric_type != faiss.METRIC_INNER_PRODUCT or index.d != store.dim:
            raise CheckpointError(f"{path}: index does not match its header")
        ids = np.sort(_index_ids(index))
        tombstones = np.unique(np.asarray(header["tombstones"], dtype=np.int64))
        if (
            len(ids) != index.ntotal
            or (len(ids) > 1 and (ids[1:] == ids[:-1]).any())  # duplicate ids
            or (store.kind != "hnsw" and len(tombstones))  # flat and ivf remove for real
            or not _sorted_contains(ids, tombstones).all()
            or index.ntotal - len(tombstones) != header["ntotal"]
        ):
            raise CheckpointError(f"{path}: index does not match its header")
        if store.kind == "hnsw":
            inner.hnsw.efSearch = store.ef_search
        if store.kind == "ivf":
            index.nprobe = min(store.ivf_nprobe, int(index.nlist))
            store.ivf_trained_on = header["ivf_trained_on"]
        store._index = index
        store._ids_cache = ids
        store._tombstones = set(tombstones.tolist())
        store.extra = header["extra"]
        return store, header["generation"]


def _open_regular(path: Path) -> BinaryIO:
    """Open ``path`` for reading only if it is a regular file (never blocks on a FIFO)."""
    # O_NONBLOCK: opening a FIFO without a writer returns at once instead of hanging start-up
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise CheckpointError(f"{path}: not a regular file")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def _check_header(header: Any, path: Path) -> dict[str, Any]:
    """The checkpoint header with every field type- and range-checked; CheckpointError if not."""

    def bad(what: str) -> CheckpointError:
        return CheckpointError(f"{path}: bad checkpoint header ({what})")

    def integer(name: str, lo: int, hi: int) -> int:
        value = header.get(name)
        # bool is an int subclass: true/false are not sizes
        if type(value) is not int or not lo <= value <= hi:
            raise bad(f"{name} must be an integer in [{lo}, {hi}], got {value!r:.40}")
        return value

    if not isinstance(header, dict):
        raise bad(f"a JSON object was expected, got {type(header).__name__}")
    if header.get("format_version") != FORMAT_VERSION:
        version = header.get("format_version")
        raise CheckpointError(f"{path}: unsupported format version {version!r:.40}")
    kind = header.get("kind")
    if kind not in KINDS:
        raise bad(f"kind must be one of {KINDS}, got {kind!r:.40}")
    out: dict[str, Any] = {"kind": kind}
    out["dim"] = integer("dim", 1, _MAX_DIM)
    for name in ("hnsw_m", "ef_search", "ef_construction"):
        out[name] = integer(name, 1, _MAX_PARAM)
    # written since the ivf kind; older checkpoints (flat / hnsw) lack them
    out["ivf_nprobe"] = integer("ivf_nprobe", 1, _MAX_PARAM) if "ivf_nprobe" in header else 32
    out["ivf_trained_on"] = (
        integer("ivf_trained_on", 0, _MAX_INT64) if "ivf_trained_on" in header else 0
    )
    out["generation"] = integer("generation", 0, _MAX_INT64)
    out["ntotal"] = integer("ntotal", 0, _MAX_INT64)
    tombstones = header.get("tombstones")
    if not isinstance(tombstones, list) or not all(
        type(t) is int and 0 <= t <= _MAX_INT64 for t in tombstones
    ):
        raise bad("tombstones must be a list of non-negative integers")
    out["tombstones"] = tombstones
    extra = header.get("extra")
    extra = {} if extra is None else extra
    if not isinstance(extra, dict):
        raise bad("extra must be an object")
    out["extra"] = dict(extra)
    return out


def _crc_of(f: BinaryIO, n: int) -> int:
    """crc32 of the next ``n`` bytes of ``f``, read in chunks; CheckpointError if fewer."""
    crc, left = 0, n
    while left:
        data = f.read(min(left, _CHUNK))
        if not data:
            raise CheckpointError(f"truncated checkpoint ({n - left} of {n} payload bytes)")
        crc = zlib.crc32(data, crc)
        left -= len(data)
    return crc


class _CrcWriter:
    """File sink that counts and checksums what faiss writes."""

    def __init__(self, f: BinaryIO) -> None:
        self.f = f
        self.length = 0
        self.crc = 0

    def write(self, data: bytes) -> int:
        self.f.write(data)
        self.length += len(data)
        self.crc = zlib.crc32(data, self.crc)
        return len(data)


class _LimitedReader:
    """File source limited to the payload that counts what faiss reads (crc checked before)."""

    def __init__(self, f: BinaryIO, limit: int) -> None:
        self.f = f
        self.limit = limit
        self.length = 0

    def read(self, n: int) -> bytes:
        data = self.f.read(min(n, self.limit - self.length))
        self.length += len(data)
        return data


def _read_exact(f: BinaryIO, n: int) -> bytes:
    data = f.read(n)
    if len(data) != n:
        raise CheckpointError(f"truncated checkpoint (wanted {n} bytes, got {len(data)})")
    return data


def _index_ids(index: faiss.Index) -> NDArray[np.int64]:
    """Every id an index holds (any order): an IDMap2's map, or the ids in an IVF's lists."""
    if isinstance(index, faiss.IndexIVF):
        lists = index.invlists
        parts = [np.zeros(0, np.int64)]
        for i in range(index.nlist):
            n = lists.list_size(i)
            if n:
                parts.append(faiss.rev_swig_ptr(lists.get_ids(i), n).astype(np.int64))
        return np.concatenate(parts)
    return faiss.vector_to_array(index.id_map).astype(np.int64, copy=False)


def _sorted_contains(haystack: NDArray[np.int64], needles: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Membership mask (m,) of ``needles`` in the ascending array ``haystack`` (n,)."""
    if not len(haystack):
        return np.zeros(len(needles), dtype=bool)
    pos = np.minimum(np.searchsorted(haystack, needles), len(haystack) - 1)
    return haystack[pos] == needles


def _as_ids(int_ids: Any) -> NDArray[np.int64]:
    """Ids as a contiguous int64 (n,) array."""
    ids = np.ascontiguousarray(np.asarray(int_ids, dtype=np.int64).reshape(-1))
    if (ids < 0).any():
        raise InvalidInput("ids must be >= 0", field="ids")
    return ids
