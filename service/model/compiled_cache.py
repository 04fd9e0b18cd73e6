"""The cache of compiled models: one folder per model sha + engine + precision + CPU + rewrite.

OpenVINO compiles the ONNX file for the CPU at every start (seconds); with its ``CACHE_DIR`` it
writes the compiled blob once and imports it at the next start. The service gives it a folder
of its own per key, so an entry is never offered to another model file, engine, precision,
engine version, CPU or in-memory graph rewrite (a copied data directory on another machine
starts a new entry), and a folder can be deleted at any time. ``key.json`` in each folder says
what the key is made of. The int8 graph ONNX Runtime runs (``quantise``) is kept the same way,
its recipe in the key's ``rewrite``, and so is OpenVINO's rewritten graph (``read_graph``).
``engine="auto"``'s choice is a small JSON record beside the folders (``read_choice``), keyed by
everything the choice depends on.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import platform
import secrets
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

log = logging.getLogger(__name__)


def _cpuinfo() -> dict[str, str]:
    """The first value of every /proc/cpuinfo field (empty where there is none)."""
    fields: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                fields.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    return fields


def _flags(fields: dict[str, str]) -> set[str]:
    """Feature flags of parsed /proc/cpuinfo fields ("flags" on x86, "Features" on ARM)."""
    return set((fields.get("flags") or fields.get("Features") or "").split())


def cpu_flags() -> set[str]:
    """The CPU's feature flags (empty where unknown)."""
    return _flags(_cpuinfo())


def _name(fields: dict[str, str]) -> str:
    return fields.get("model name") or platform.processor() or platform.machine() or "unknown"


def cpu_name() -> str:
    """The CPU's model name (/proc/cpuinfo, else what platform says)."""
    return _name(_cpuinfo())


def cpu_identity() -> str:
    """The CPU model name and its sorted feature flags (from /proc/cpuinfo where there is one)."""
    fields = _cpuinfo()  # read once for both the name and the flags
    return f"{_name(fields)}|{' '.join(sorted(_flags(fields)))}"


@dataclass(frozen=True)
class CacheKey:
    """What a compiled model depends on."""

    model_sha256: str
    engine: str  # "openvino"; "onnxruntime" for the int8 graph (quantise.py)
    engine_version: str
    precision: str  # "fp32", "bf16", "int8"
    cpu: str  # cpu_identity()
    rewrite: str = ""  # graph_rewrite tag of the in-memory graph compiled ("": the file's bytes)

    def folder_name(self) -> str:
        """``<engine>-<precision>-<sha 16>-<digest of version + CPU (+ rewrite) 12>``."""
        parts = f"{self.engine_version}\n{self.cpu}"
        if self.rewrite:  # unrewritten entries keep the folder names they had
            parts += f"\n{self.rewrite}"
        rest = hashlib.sha256(parts.encode()).hexdigest()
        return f"{self.engine}-{self.precision}-{self.model_sha256[:16]}-{rest[:12]}"


def file_sha256(path: Path) -> str:
    """sha256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def entry_folder(root: Path, key: CacheKey) -> Path:
    """The folder of ``key`` under ``root`` (created, with its key.json)."""
    folder = Path(root) / key.folder_name()
    folder.mkdir(parents=True, exist_ok=True)
    marker = folder / "key.json"
    if not marker.is_file():
        tmp = folder / f".key.json.{os.getpid()}.{secrets.token_hex(4)}"
        tmp.write_text(json.dumps(asdict(key), indent=1) + "\n")
        os.replace(tmp, marker)
    return folder


def snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    """name -> (size, mtime ns) of the compiled blobs in a cache folder."""
    out = {}
    for p in folder.iterdir():
        if p.is_file() and p.name != "key.json" and not p.name.startswith("."):
            st = p.stat()
            out[p.name] = (st.st_size, st.st_mtime_ns)
    return out


def clear(folder: Path) -> None:
    """Delete a cache folder (a corrupt entry); the next compile writes a new one."""
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True, exist_ok=True)


# --- the engine choice (engine="auto"): measured once per key, read back at the next start ------

CHOICE_FORMAT = 1  # bump when the record's meaning changes: it is part of the key


def choice_path(root: Path, key: dict) -> Path:
    """The record of ``key`` (a dict of what the choice depends on, ``model_sha256`` in it):
    ``choice-<sha 16>-<digest of the whole key 12>.json`` directly under ``root``."""
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()
    return Path(root) / f"choice-{str(key.get('model_sha256', ''))[:16]}-{digest[:12]}.json"


def read_choice(root: Path, key: dict) -> dict | None:
    """The record written for ``key``; None where there is none (quietly) or where it cannot be
    read or is not one for this key (with a warning): the caller measures again."""
    path = choice_path(root, key)
    try:
        if not path.is_file():
            return None
        record = json.loads(path.read_text())
        if not isinstance(record, dict) or record.get("key") != key:
            raise ValueError("not a record of this key")
        chosen = record["chosen"]
        if not isinstance(chosen, dict) or not isinstance(record["candidates"], list):
            raise ValueError("no chosen engine or candidates")
        for name in ("engine", "precision", "rewrite"):
            if not isinstance(chosen.get(name), str):
                raise ValueError(f"chosen {name} is not a string")
        return record
    except (OSError, ValueError, KeyError, TypeError) as exc:
        log.warning("engine choice record %s unusable (%s); measuring again", path, exc)
        return None


def write_choice(root: Path, key: dict, record: dict) -> Path | None:
    """Write ``record`` (with ``key``) for the next start; None where the disk refuses (the
    choice is then measured again next time, the start goes on)."""
    path = choice_path(root, key)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}")
        tmp.write_text(json.dumps({**record, "key": key}, indent=1) + "\n")
        os.replace(tmp, path)
    except OSError as exc:
        log.warning("engine choice record %s not writable (%s)", path, exc)
        return None
    return path


# --- a rewritten graph (graph_rewrite) kept whole, so that it is not made again at each start ---

_GRAPH, _GRAPH_META = "graph.onnx", "graph.json"


def read_graph(folder: Path) -> tuple[bytes, str, dict] | None:
    """(graph bytes, rewrite tag, rewrite report) kept in ``folder``; None where there is none
    or it does not match its sha (then it is made again)."""
    try:
        meta = folder / _GRAPH_META
        if not meta.is_file():
            return None
        info = json.loads(meta.read_text())
        data = (folder / _GRAPH).read_bytes() if info["tag"] else b""
        if hashlib.sha256(data).hexdigest() != info["sha256"]:
            raise ValueError("the graph does not match its sha")
        return data, str(info["tag"]), dict(info["report"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        log.warning("rewritten graph %s unusable (%s); rewriting", folder, exc)
        return None


def write_graph(folder: Path, data: bytes, tag: str, report: dict) -> None:
    """Keep a rewritten graph (``data``: b"" where nothing was rewritten) for the next start:
    the graph first, its sha last, so that a torn write is made again."""
    meta = {"tag": tag, "report": report, "sha256": hashlib.sha256(data).hexdigest()}
    try:
        for name, payload in ((_GRAPH, data), (_GRAPH_META, json.dumps(meta).encode())):
            if name == _GRAPH and not tag:
                continue
            tmp = folder / f".{name}.{os.getpid()}.{secrets.token_hex(4)}"
            tmp.write_bytes(payload)
            os.replace(tmp, folder / name)
    except OSError as exc:
        log.warning("rewritten graph %s not writable (%s)", folder, exc)
