"""Online model rollout across two replicas on one PostgreSQL catalog (faiss per replica),
measured under load: queries to both replicas and writes to them in turn, before, during and
after the rollout (``service/rollout.py``).

Two real ``pcan serve`` subprocesses on 127.0.0.1 serve the demo model (ORT and faiss at 1
thread each). The new model is the demo model with one weight tensor scaled by 1.001: another
sha256, the same preprocessing and descriptor size, slightly different descriptors, the same
cost per submap. ``POST /v1/admin/reindex`` goes to replica a, which leads; b follows.

Reported: queries answered on each replica during the rollout and after, 5xx and other
non-2xx answers, writes made during the rollout and how many of them are missing afterwards
(from either replica), and the time from the POST to each replica serving the new sha (its
``/v1/info`` polled every 20 ms). At the end both replicas must serve the new sha with the
catalog's descriptors all of it.

``--milvus``: both replicas keep their vectors in one real Milvus standalone server (started as
``bench.milvus_replicas`` starts it); the leader fills a new collection set beside the serving
one, both switch to it with the catalog, and the old set must be gone at the end.

    .venv/bin/python -m bench.rollout_replicas [--n 150] [--pace 0.05] [--after 5] [--nice 10]
        [--milvus]
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import shutil
import tempfile
import threading
import time
from pathlib import Path

import httpx
import psycopg
from psycopg import sql

from bench import replicas
from bench.engines import cpu_flags
from bench.grouping import cpu_model
from bench.load import cloud_bytes

KEY, ADMIN = "bench-rollout-key", "bench-rollout-admin"
H, A = {"X-API-Key": KEY}, {"X-API-Key": ADMIN}


def make_models(root: Path) -> tuple[Path, Path]:
    """The demo model, and a copy with one initializer scaled (another sha256)."""
    import hashlib

    import numpy as np
    import onnx
    from onnx import numpy_helper

    from service.settings import DEMO_MODEL

    old, new = root / "models" / "old", root / "models" / "new"
    for d in (old, new):
        shutil.copytree(DEMO_MODEL.parent, d)
    model = onnx.load(new / "model.onnx")
    floats = [t for t in model.graph.initializer if t.data_type == onnx.TensorProto.FLOAT]
    init = max(floats, key=lambda t: int(np.prod(t.dims)))
    arr = numpy_helper.to_array(init) * np.float32(1.001)
    init.CopyFrom(numpy_helper.from_array(arr.astype(np.float32), init.name))
    onnx.save(model, new / "model.onnx")
    manifest = json.loads((new / "manifest.json").read_text())
    manifest["sha256"] = hashlib.sha256((new / "model.onnx").read_bytes()).hexdigest()
    (new / "manifest.json").write_text(json.dumps(manifest, indent=2))
    return old / "model.onnx", new / "model.onnx"


class Server(replicas.Server):
    key = KEY

    def __init__(self, root: Path, name: str, model: Path, env: dict[str, str]) -> None:
        super().__init__(root, name, env, 1, model=model)

    def info(self) -> dict:
        return self.client.get("/v1/info").json()


class Load:
    """A query client per replica and one writer alternating between them, paced."""

    def __init__(self, servers: list[Server], n_map: int, pace_s: float) -> None:
        self.servers, self.n_map, self.pace_s = servers, n_map, pace_s
        self.stop = threading.Event()
        self.phase = "before"  # before, during, after
        self.q: dict[tuple[str, str], dict[int, int]] = {}  # (replica, phase) -> code -> count
        self.w: dict[tuple[str, str], dict[int, int]] = {}
        self.errors: list[str] = []
        self.written: dict[str, str] = {}  # acknowledged id -> phase
        self.tried: dict[str, str] = {}  # every write sent -> phase
        self.threads = [threading.Thread(target=self._query, args=(s,)) for s in servers]
        self.threads.append(threading.Thread(target=self._write))

    def _note(self, table, server: Server, code: int, phase: str) -> None:
        counts = table.setdefault((server.name, phase), {})
        counts[code] = counts.get(code, 0) + 1

    def _query(self, s: Server) -> None:
        i = 0
        while not self.stop.is_set():
            phase = self.phase
            files = {"file": ("q.bin", cloud_bytes(i % self.n_map), "application/octet-stream")}
            try:
                r = s.client.post("/v1/query", data={"format": "pnv-bin", "top_k": 5}, files=files)
                code = r.status_code
            except RuntimeError:  # the client closed: the run ended
                return
            except httpx.HTTPError as exc:
                code = 0
                self.errors.append(f"query on {s.name}: {exc!r}")
            self._note(self.q, s, code, phase)
            if code != 200 and len(self.errors) < 20:
                self.errors.append(f"query on {s.name}: {code}")
            i += 1
            time.sleep(self.pace_s)

    def _write(self) -> None:
        i = 0
        while not self.stop.is_set():
            s, phase = self.servers[i % len(self.servers)], self.phase
            sid = f"w{i:05d}"
            files = {"file": (f"{sid}.bin", cloud_bytes(50_000 + i), "application/octet-stream")}
            self.tried[sid] = phase
            try:
                r = s.client.post(
                    "/v1/submaps", data={"id": sid, "format": "pnv-bin"}, files=files, headers=H
                )
                code = r.status_code
            except RuntimeError:  # the client closed: the run ended
                return
            except httpx.HTTPError as exc:
                code = 0
                self.errors.append(f"write {sid} on {s.name}: {exc!r}")
            self._note(self.w, s, code, phase)
            if code == 201:
                self.written[sid] = phase
            elif len(self.errors) < 20:
                self.errors.append(f"write {sid} on {s.name}: {code}")
            i += 1
            time.sleep(self.pace_s)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pg", default="postgresql://postgres@127.0.0.1:5432/postgres")
    ap.add_argument("--n", type=int, default=150, help="submaps in the map before the rollout")
    ap.add_argument("--pace", type=float, default=0.05, help="s between one client's requests")
    ap.add_argument("--before", type=float, default=3.0, help="s of load before the rollout")
    ap.add_argument("--after", type=float, default=5.0, help="s of load after both switched")
    ap.add_argument("--poll-s", type=float, default=0.5)
    ap.add_argument(
        "--nice", type=int, default=10, help="PCAN_API__BULK_NICE: the re-embedding's niceness"
    )
    ap.add_argument("--timeout", type=float, default=900.0)
    ap.add_argument("--milvus", action="store_true", help="vectors in one real Milvus server")
    args = ap.parse_args()
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    print(f"CPU: {cpu_model()}; flags: {cpu_flags()}; {os.cpu_count()} logical CPUs")
    print(f"load average before: {os.getloadavg()}")
    name = f"pcan_bench_{secrets.token_hex(4)}"
    admin = psycopg.connect(args.pg, autocommit=True)
    admin.execute(sql.SQL("CREATE DATABASE {}").format(sql.Identifier(name)))
    pg_url = args.pg.rpartition("/")[0] + "/" + name
    servers: list[Server] = []
    milvus = None
    try:
        with tempfile.TemporaryDirectory(prefix="pcan-bench-rollout-") as tmp:
            root = Path(tmp)
            old, new = make_models(root)
            if args.milvus:
                from bench.milvus_replicas import milvus_server_module, start_server

                milvus = start_server(milvus_server_module(), root / "milvus")
            env = {
                "PCAN_CATALOG__URL": pg_url,
                "PCAN_CATALOG__POLL_S": str(args.poll_s),
                "PCAN_AUTH__ADMIN_KEYS": json.dumps([ADMIN]),
                "PCAN_MODEL__ROLLOUT_DIR": str(root / "models"),
                "PCAN_INDEX__THREADS": "1",
                "PCAN_MODEL__ENGINE": "onnxruntime",  # the rollout, not the engine choice
                "PCAN_API__BULK_NICE": str(args.nice),
                "PCAN_API__WORKER_THREADS": "2",
                "PCAN_API__QUERY_QUEUE": "64",
                "PCAN_API__INGEST_QUEUE": "64",
                "PCAN_VERIFY__MODE": "off",
                "PCAN_LOG_LEVEL": "INFO",
            }
            if milvus is not None:
                env |= {
                    "PCAN_INDEX__BACKEND": "milvus",
                    "PCAN_INDEX__MILVUS_URI": milvus.uri,
                    "PCAN_INDEX__MILVUS_COLLECTION_PREFIX": "bench",
                    "PCAN_INDEX__MILVUS_TIMEOUT_S": "60",
                    "PCAN_INDEX__CHECKPOINT_EVERY": "200",  # a checkpoint flushes Milvus
                    "PCAN_MODEL__PRECISION": "fp32",
                }
            a = Server(root, "a", old, env)
            b = Server(root, "b", old, env)
            servers += [a, b]
            a.ready()
            b.ready()
            t_fill = time.perf_counter()
            for i in range(args.n):
                files = {"file": (f"m{i}.bin", cloud_bytes(i), "application/octet-stream")}
                r = a.client.post(
                    "/v1/submaps", data={"id": f"m{i:05d}", "format": "pnv-bin"}, files=files,
                    headers=H,
                )  # fmt: skip
                if r.status_code != 201:
                    raise SystemExit(f"fill: {r.status_code} {r.text}")
            print(f"map: {args.n} submaps ingested in {time.perf_counter() - t_fill:.1f} s")
            old_sha = a.info()["model"]["sha256"]
            load = Load([a, b], args.n, args.pace)
            for t in load.threads:
                t.start()
            time.sleep(args.before)
            load.phase = "during"
            t0 = time.time()
            r = a.client.post(  # loads and checks the model before it answers
                "/v1/admin/reindex", json={"model_path": str(new)}, headers=A, timeout=600
            )
            if r.status_code != 202:
                log = Path(a.log.name).read_text(errors="replace")[-3000:]
                raise SystemExit(f"rollout: {r.status_code} {r.text}\n{log}")
            new_sha = r.json()["to_sha"]
            switched: dict[str, float] = {}
            while len(switched) < 2 and time.time() - t0 < args.timeout:
                for s in (a, b):
                    if s.name not in switched and s.info()["model"]["sha256"] == new_sha:
                        switched[s.name] = time.time() - t0
                time.sleep(0.02)
            load.phase = "after"
            time.sleep(args.after)
            load.stop.set()
            for t in load.threads:
                t.join(timeout=120)
            lead = a.client.get("/v1/admin/reindex", headers=A).json()
            follow = b.client.get("/v1/admin/reindex", headers=A).json()
            # every acknowledged write on both replicas, both at the catalog's generation
            deadline = time.time() + 60
            while time.time() < deadline:
                ia, ib = a.info()["index"], b.info()["index"]
                if ia["applied_generation"] == ib["applied_generation"] == ia["generation"]:
                    break
                time.sleep(0.1)
            lost = {
                s.name: [
                    sid
                    for sid in load.written
                    if s.client.get(f"/v1/submaps/{sid}", headers=H).status_code != 200
                ]  # fmt: skip
                for s in (a, b)
            }
            infos = {s.name: s.info() for s in (a, b)}
            generations = milvus_generations(milvus) if milvus is not None else None
    finally:
        for s in servers:
            s.stop()
        if milvus is not None:
            milvus.stop()
        admin.execute(
            sql.SQL("DROP DATABASE IF EXISTS {} WITH (FORCE)").format(sql.Identifier(name))
        )
        admin.close()

    def codes(table, server: str, phase: str) -> dict[int, int]:
        return table.get((server, phase), {})

    where = "one Milvus server" if args.milvus else "faiss per replica"
    print(
        f"\nrollout {old_sha[:12]} -> {new_sha[:12]}: {args.n} submaps, {where}, poll_s "
        f"{args.poll_s:g}, pace {args.pace:g} s per client, nice {args.nice}, leader a"
    )
    print(
        f"leader: state {lead['state']}, {lead['done']}/{lead['total']} re-embedded, "
        f"{lead['replayed']} written meanwhile re-embedded, "
        f"{lead['finished_at'] - lead['started_at']:.1f} s from start to its switch"
    )
    print(f"follower: state {follow['state']}, role {follow['role']}")
    own = {"a": lead.get("finished_at"), "b": follow.get("finished_at")}  # each replica's clock
    print(
        "switched, by each replica's own status (finished_at - the POST): "
        + ", ".join(f"{k} {v - t0:.2f} s" for k, v in own.items() if v is not None)
        + f"; the follower {own['b'] - own['a']:+.2f} s after the leader"
        if None not in own.values()
        else "switch times: missing"
    )
    print("\n| replica | role | /v1/info shows the new sha after (s) | queries during | 5xx "
          "| other non-200 | queries after | writes during (acked / sent) | lost |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for s, role in (("a", "leader"), ("b", "follower")):
        qd = codes(load.q, s, "during")
        qa = codes(load.q, s, "after")
        wd = codes(load.w, s, "during")
        sent = sum(wd.values())
        acked = wd.get(201, 0)
        five = sum(n for d in (qd, wd) for c, n in d.items() if c >= 500)
        other = sum(n for c, n in qd.items() if c not in (200,) and c < 500)
        other += sum(n for c, n in wd.items() if c not in (201,) and c < 500)
        print(
            f"| {s} | {role} | {switched.get(s, float('nan')):.2f} | {qd.get(200, 0)} | {five} "
            f"| {other} | {qa.get(200, 0)} | {acked} / {sent} | {len(lost[s])} |"
        )
    n5xx = sum(n for t in (load.q, load.w) for d in t.values() for c, n in d.items() if c >= 500)
    during = [sid for sid, ph in load.written.items() if ph == "during"]
    print(
        f"\nwrites acknowledged: {len(load.written)} ({len(during)} during the rollout); "
        f"lost on a: {len(lost['a'])}, on b: {len(lost['b'])}"
    )
    print(f"5xx answers in all: {n5xx}; errors: {load.errors[:5]}")
    for s, info in infos.items():
        idx = info["index"]
        print(
            f"{s}: model {info['model']['sha256'][:12]}, index {idx['model_sha'][:12]}, "
            f"size {idx['size']}, count {idx['count']}, model_shas {idx['model_shas']}"
        )
    if generations is not None:
        print(f"Milvus collection sets of prefix bench on the server at the end: {generations}")
    print(f"load average after: {os.getloadavg()}")


def milvus_generations(server) -> list[str]:
    """The collection sets of prefix ``bench`` on the server once the old one had time to go
    (the last replica to switch drops it)."""
    from pymilvus import MilvusClient

    from service.index.milvus_generations import generation_prefixes

    client = MilvusClient(uri=server.uri)
    try:
        deadline = time.time() + 60
        while True:
            found = sorted(generation_prefixes("bench", client.list_collections()))
            if len(found) <= 1 or time.time() > deadline:
                return found
            time.sleep(0.2)
    finally:
        client.close()


if __name__ == "__main__":
    main()
