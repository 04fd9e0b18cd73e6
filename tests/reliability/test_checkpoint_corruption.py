"""A corrupt vector-store checkpoint never keeps the service down: it is set aside and rebuilt.

The catalog is the truth and the faiss checkpoint is derived. Each case below replaces a good
checkpoint with a bad one (a header that is a JSON list, lacks a field, has impossible values or
lengths, random bytes, a truncated file, a directory, a FIFO, a symlink loop); MapIndex must
open, say it rebuilt from the catalog, move the bad file aside as ``vectors.faiss.corrupt-*`` and
answer searches exactly like a fresh rebuild. A FIFO must not block the start (bounded join).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import stat
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np
import pytest

from service.index.map_index import CHECKPOINT_FILE, MapIndex
from service.index.store import CHECKPOINT_MAGIC, CHECKPOINT_PREFIX, CheckpointError, VectorStore

D = 32
SHA = "d" * 64
OPEN_TIMEOUT_S = 20.0
T = TypeVar("T")


def unit(rng: np.random.Generator, n: int) -> np.ndarray:
    x = rng.normal(size=(n, D)).astype(np.float32)
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def build_map(data_dir: Path, kind: str) -> None:
    """40 submaps, 5 of them deleted (HNSW keeps tombstones), closed with a good checkpoint."""
    idx = MapIndex(data_dir, model_sha=SHA, dim=D, kind=kind, hnsw_m=8, ef_construction=40)
    idx.open()
    descs = unit(np.random.default_rng(0), 40)
    idx.add_many([{"id": f"s{i:02d}", "descriptor": descs[i]} for i in range(40)])
    for i in range(0, 25, 5):
        idx.delete(f"s{i:02d}")
    idx.close()
    assert (data_dir / CHECKPOINT_FILE).is_file()


def split(raw: bytes) -> tuple[dict, bytes, int, int]:
    """A checkpoint's (header, payload, payload length, payload crc)."""
    _magic, hlen, plen, crc = CHECKPOINT_PREFIX.unpack(raw[: CHECKPOINT_PREFIX.size])
    header = json.loads(raw[CHECKPOINT_PREFIX.size : CHECKPOINT_PREFIX.size + hlen])
    return header, raw[CHECKPOINT_PREFIX.size + hlen :], plen, crc


def with_header(raw: bytes, edit: Callable[[dict], object]) -> bytes:
    """The checkpoint with its header replaced by ``edit(header)``, lengths and crc still right."""
    header, payload, plen, crc = split(raw)
    new = json.dumps(edit(header)).encode()
    return CHECKPOINT_PREFIX.pack(CHECKPOINT_MAGIC, len(new), plen, crc) + new + payload


def _without(key: str) -> Callable[[dict], dict]:
    return lambda h: {k: v for k, v in h.items() if k != key}


def _setting(key: str, value: object) -> Callable[[dict], dict]:
    return lambda h: {**h, key: value}


def _huge_header_length(raw: bytes) -> bytes:
    _magic, _hlen, plen, crc = CHECKPOINT_PREFIX.unpack(raw[: CHECKPOINT_PREFIX.size])
    return (
        CHECKPOINT_PREFIX.pack(CHECKPOINT_MAGIC, 2**62, plen, crc) + raw[CHECKPOINT_PREFIX.size :]
    )


def _huge_payload_length(raw: bytes) -> bytes:
    _magic, hlen, _plen, crc = CHECKPOINT_PREFIX.unpack(raw[: CHECKPOINT_PREFIX.size])
    return (
        CHECKPOINT_PREFIX.pack(CHECKPOINT_MAGIC, hlen, 2**62, crc) + raw[CHECKPOINT_PREFIX.size :]
    )


BYTE_CASES: dict[str, Callable[[bytes], bytes]] = {
    "header is a JSON list": lambda raw: with_header(raw, lambda h: list(h.items())),
    "header lacks hnsw_m": lambda raw: with_header(raw, _without("hnsw_m")),
    "dim is 0": lambda raw: with_header(raw, _setting("dim", 0)),
    "tombstones is null": lambda raw: with_header(raw, _setting("tombstones", None)),
    "header length 2^62": _huge_header_length,
    "payload length 2^62": _huge_payload_length,
    "dim is a string": lambda raw: with_header(raw, _setting("dim", str(D))),
    "generation is true": lambda raw: with_header(raw, _setting("generation", True)),
    "extra is a list": lambda raw: with_header(raw, _setting("extra", [1])),
    "unknown kind": lambda raw: with_header(raw, _setting("kind", "pq")),
    "ivf_nprobe is 0": lambda raw: with_header(raw, _setting("ivf_nprobe", 0)),
    "ivf_trained_on is negative": lambda raw: with_header(raw, _setting("ivf_trained_on", -1)),
    "kind of another payload": lambda raw: with_header(
        raw, lambda h: {**h, "kind": "flat" if h["kind"] != "flat" else "ivf"}
    ),
    "tombstone not in the index": lambda raw: with_header(
        raw,
        lambda h: {**h, "tombstones": [10**9], "ntotal": h["ntotal"] + len(h["tombstones"]) - 1},
    ),
    "random garbage": lambda raw: np.random.default_rng(5).bytes(len(raw)),
    "magic then garbage": lambda raw: CHECKPOINT_MAGIC + np.random.default_rng(6).bytes(len(raw)),
    "truncated": lambda raw: raw[: len(raw) // 2],
    "payload bit flipped": lambda raw: raw[:-40] + bytes([raw[-40] ^ 0x10]) + raw[-39:],
    "empty file": lambda raw: b"",
}


def _directory(path: Path) -> None:
    path.unlink()
    path.mkdir()
    (path / "inside").write_bytes(b"x")  # non-empty: a rename over it would fail too


def _fifo(path: Path) -> None:
    path.unlink()
    os.mkfifo(path)


def _symlink_loop(path: Path) -> None:
    path.unlink()
    path.symlink_to(path.name)


FS_CASES: dict[str, Callable[[Path], None]] = {
    "directory": _directory,
    "fifo": _fifo,
    "symlink loop": _symlink_loop,
}


def bounded(fn: Callable[[], T], ckpt: Path, what: str) -> T:
    """``fn()`` in a thread: a call that blocks fails the test instead of hanging the run."""
    out: list[T] = []
    errors: list[BaseException] = []

    def run() -> None:
        try:
            out.append(fn())
        except BaseException as exc:
            errors.append(exc)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(OPEN_TIMEOUT_S)
    if t.is_alive():
        _release_fifo(ckpt)
        t.join(5)
        pytest.fail(f"{what} still blocked after {OPEN_TIMEOUT_S:g} s")
    if errors:
        raise errors[0]
    return out[0]


def open_bounded(data_dir: Path, kind: str) -> MapIndex:
    idx = MapIndex(data_dir, model_sha=SHA, dim=D, kind=kind, hnsw_m=8, ef_construction=40)
    bounded(idx.open, data_dir / CHECKPOINT_FILE, "MapIndex.open()")
    return idx


def _release_fifo(path: Path) -> None:
    """Unblock a reader stuck in open() on a FIFO by opening (and closing) its write end."""
    with contextlib.suppress(OSError):
        os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))


def search_answers(idx: MapIndex) -> list[list[tuple[str, float]]]:
    queries = unit(np.random.default_rng(9), 12)
    return [[(rec.id, round(d, 4)) for rec, d in row] for row in idx.search(queries, 5)]


@pytest.fixture(scope="module", params=["flat", "hnsw", "ivf"])
def good_map(request, tmp_path_factory) -> tuple[str, Path, list]:
    """(kind, a data dir with a good checkpoint, search answers of a fresh rebuild)."""
    kind = request.param
    data_dir = tmp_path_factory.mktemp(f"good-{kind}")
    build_map(data_dir, kind)
    fresh = tmp_path_factory.mktemp(f"fresh-{kind}")
    shutil.copy(data_dir / "catalog.sqlite3", fresh / "catalog.sqlite3")  # closed: WAL merged
    idx = MapIndex(fresh, model_sha=SHA, dim=D, kind=kind, hnsw_m=8, ef_construction=40)
    idx.open()
    assert idx.opened_from == "rebuild"
    answers = search_answers(idx)
    idx.close()
    return kind, data_dir, answers


def _corrupt_copy(good: Path, tmp_path: Path, case: str) -> Path:
    data_dir = tmp_path / "data"
    shutil.copytree(good, data_dir)
    ckpt = data_dir / CHECKPOINT_FILE
    if case in BYTE_CASES:
        ckpt.write_bytes(BYTE_CASES[case](ckpt.read_bytes()))
    else:
        FS_CASES[case](ckpt)
    return data_dir


@pytest.mark.parametrize("case", [*BYTE_CASES, *FS_CASES])
def test_corrupt_checkpoint_is_set_aside_and_rebuilt(good_map, tmp_path: Path, case: str) -> None:
    kind, good, fresh_answers = good_map
    data_dir = _corrupt_copy(good, tmp_path, case)
    ckpt = data_dir / CHECKPOINT_FILE
    with pytest.raises(CheckpointError):  # the store refuses it with its own error, nothing raw
        bounded(lambda: VectorStore.load(ckpt), ckpt, "VectorStore.load()")

    idx = open_bounded(data_dir, kind)
    try:
        assert idx.opened_from == "rebuild"
        aside = [p.name for p in data_dir.iterdir() if ".corrupt-" in p.name]
        assert aside and aside[0].startswith(f"{CHECKPOINT_FILE}.corrupt-"), aside
        assert len(aside) == 1 and idx.checkpoint_set_aside == data_dir / aside[0]
        assert idx.count() == 35 and idx.stats()["size"] == 35
        assert search_answers(idx) == fresh_answers
        # the rebuild wrote a good checkpoint in the bad one's place
        assert stat.S_ISREG(os.lstat(ckpt).st_mode)
    finally:
        idx.close()

    idx = open_bounded(data_dir, kind)
    try:
        assert idx.opened_from == "checkpoint"
        assert search_answers(idx) == fresh_answers
    finally:
        idx.close()


def test_good_checkpoint_still_loads(good_map, tmp_path: Path) -> None:
    kind, good, fresh_answers = good_map
    data_dir = tmp_path / "data"
    shutil.copytree(good, data_dir)
    idx = open_bounded(data_dir, kind)
    try:
        assert idx.opened_from == "checkpoint"
        assert search_answers(idx) == fresh_answers
        assert not list(data_dir.glob("*.corrupt-*"))
    finally:
        idx.close()
