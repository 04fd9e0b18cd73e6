"""Every settings leaf reaches the code: set each through PCAN_* to a distinctive valid value,
start `pcan serve` (uvicorn.run replaced), run the app's lifespan and find each value in the
objects it built (engine, index, vector store, preprocessing, admission, middleware, uvicorn's
protocol) or in a behaviour that only that value explains (top_k limit, stored clouds, keys).
A new setting without an entry here fails the test, as does one that stops arriving."""

from __future__ import annotations

import json
import logging
from pathlib import Path

from apihelpers import pnv_bytes
from fastapi.testclient import TestClient
from pydantic import BaseModel
from threadpoolctl import ThreadpoolController
from typer.testing import CliRunner

from service.settings import Settings

W, R, A = "w-key-reach", "r-key-reach", "a-key-reach"
BOX = [-31.0, 32.0, -33.0, 34.0, -6.0, 21.0]


def leaves(model: type[BaseModel], prefix: str = "") -> list[str]:
    out = []
    for name, field in model.model_fields.items():
        ann = field.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out += leaves(ann, f"{prefix}{name}.")
        else:
            out.append(prefix + name)
    return out


def values(tiny_model: Path, tmp_path: Path, pg_url: str) -> dict[str, tuple[str, object]]:
    """leaf -> (environment value, the value expected where it lands)."""
    from service.confidence import ConfidenceModel
    from service.settings import DEMO_MODEL

    shipped = json.loads((DEMO_MODEL.parent / "confidence.json").read_text())
    confidence = tmp_path / "reach-confidence.json"
    confidence.write_text(json.dumps({**shipped, "meta": {"reach": True}}))
    ConfidenceModel.load(confidence)
    return {
        "model.path": (str(tiny_model), tiny_model),
        "model.threads": ("3", 3),
        "model.rollout_dir": (
            str(tmp_path / "reach-models"),
            (tmp_path / "reach-models").resolve(),
        ),
        "model.max_batch": ("5", 5),
        "model.engine": ("auto", "auto"),
        "model.precision": ("fp32", "fp32"),
        "model.compile_cache": ("true", True),
        "model.cache_dir": (str(tmp_path / "reach-compiled"), tmp_path / "reach-compiled"),
        "model.fold_bn": ("false", False),
        "model.long_max": ("false", False),
        "model.tile_max": ("false", False),
        "preprocess.crop_radius_m": ("31.5", 31.5),
        "preprocess.crop_box_m": (json.dumps(BOX), tuple(BOX)),
        "preprocess.ground": ("ransac_tiles", "ransac_tiles"),
        "preprocess.ground_threshold_m": ("0.45", 0.45),
        "preprocess.ransac_iterations": ("321", 321),
        "preprocess.ground_max_tilt_deg": ("11.5", 11.5),
        "preprocess.ground_below_penalty": ("1.25", 1.25),
        "preprocess.ground_seed_cell_m": ("2.5", 2.5),
        "preprocess.ransac_score_points": ("4321", 4321),
        "preprocess.ground_tile_m": ("12.5", 12.5),
        "preprocess.ground_tile_max_offset_m": ("2.25", 2.25),
        "preprocess.leaf_start_m": ("1.1", 1.1),
        "preprocess.leaf_step_m": ("0.05", 0.05),
        "preprocess.min_points": ("333", 333),
        "preprocess.mean_radius": ("0.45", 0.45),
        "preprocess.flip_sign": ("false", False),
        "preprocess.height_std_min": ("0.06", 0.06),
        "preprocess.kdtree_workers": ("2", 2),
        "preprocess.seed": ("7", 7),
        "api.trust_forwarded": ("true", True),
        "api.forwarded_allow_ips": ("10.1.2.3", "10.1.2.3"),
        "index.data_dir": (str(tmp_path / "reach-data"), tmp_path / "reach-data"),
        "index.max_maps": ("3", 3),
        "index.kind": ("hnsw", "hnsw"),
        "index.hnsw_m": ("12", 12),
        "index.ef_search": ("77", 77),
        "index.ivf_nprobe": ("9", 9),
        "index.threads": ("2", 2),
        "index.checkpoint_every": ("123", 123),
        "index.store_clouds": ("false", False),
        "catalog.url": (pg_url, pg_url),
        "catalog.pool_size": ("3", 3),
        "catalog.timeout_s": ("4.5", 4.5),
        "catalog.poll_s": ("0.25", 0.25),
        # the serve run below is on faiss; the milvus leaves are read from a Milvus index built
        # by get_index from the same environment with backend=milvus (test_milvus_leaves...)
        "index.backend": ("faiss", "faiss"),
        "index.milvus_uri": (str(tmp_path / "reach.db"), str(tmp_path / "reach.db")),
        "index.milvus_token": ("user:reach-token", "user:reach-token"),
        "index.milvus_collection_prefix": ("reach_x", "reach_x"),
        "index.milvus_index": ("IVF_FLAT", "IVF_FLAT"),
        "index.milvus_index_params": ('{"nlist": 7}', {"nlist": 7}),
        "index.milvus_search_params": ('{"nprobe": 3}', {"nprobe": 3}),
        "index.milvus_timeout_s": ("7.25", 7.25),
        "index.milvus_search_consistency": ("Strong", "Strong"),
        "api.host": ("127.0.0.9", "127.0.0.9"),
        "api.port": ("8123", 8123),
        "api.max_body_bytes": ("5000000", 5_000_000),
        "api.max_points": ("123456", 123_456),
        "api.max_top_k": ("7", 7),
        "api.request_timeout_s": ("12.5", 12.5),
        "api.worker_threads": ("3", 3),
        "api.blas_threads": ("3", 3),
        "api.query_queue": ("2", 2),
        "api.ingest_slots": ("2", 2),
        "api.ingest_queue": ("3", 3),
        "api.bulk_slots": ("2", 2),
        "api.bulk_queue": ("1", 1),
        "api.bulk_nice": ("5", 5),
        "api.queue_timeout_s": ("4.5", 4.5),
        "api.max_connections": ("77", 77),
        "api.header_timeout_s": ("6.5", 6.5),
        "api.body_timeout_s": ("7.5", 7.5),
        "api.keep_alive_timeout_s": ("9", 9),
        "api.max_header_bytes": ("20000", 20_000),
        "api.gzip_min_bytes": ("2048", 2048),
        "api.gzip_level": ("4", 4),
        "api.default_map": ("reach", "reach"),
        "auth.write_keys": (json.dumps([W]), W),
        "auth.read_keys": (json.dumps([R]), R),
        "auth.admin_keys": (json.dumps([A]), A),
        "auth.max_failures": ("5", 5),
        "auth.failure_window_s": ("33", 33.0),
        "verify.mode": ("off", "off"),
        "verify.top": ("4", 4),
        "verify.max_top": ("9", 9),
        "verify.min_score": ("0.55", 0.55),
        "verify.inlier_m": ("0.65", 0.65),
        "verify.min_overlap_score": ("0.71", 0.71),
        "verify.min_overlap_fraction": ("0.45", 0.45),
        "verify.min_overlap_m2": ("123.5", 123.5),
        "verify.min_tight_score": ("0.21", 0.21),
        "verify.min_axis_m": ("1.5", 1.5),
        "verify.min_extent_m": ("12.5", 12.5),
        "verify.max_filler_share": ("0.4", 0.4),
        "verify.max_scatter": ("0.16", 0.16),
        "verify.max_descriptor_distance": ("1.25", 1.25),
        "verify.confidence": (str(confidence), confidence),
        "verify.threads": ("2", 2),
        "log_level": ("WARNING", "WARNING"),
    }


def middleware(app, cls):
    """The instance of middleware ``cls`` in the app's built stack."""
    layer = app.middleware_stack
    while layer is not None:
        if isinstance(layer, cls):
            return layer
        layer = getattr(layer, "app", None)
    raise AssertionError(f"{cls.__name__} not in the middleware stack")


def test_every_settings_leaf_reaches_the_code(tiny_model, tmp_path, monkeypatch, pg_url) -> None:
    import uvicorn
    from starlette.middleware.gzip import GZipMiddleware

    from service.api.admission import BodyTimeoutMiddleware
    from service.api.middleware import AuthGateMiddleware, BodyLimitMiddleware
    from service.cli import app as cli

    table = values(tiny_model, tmp_path, pg_url)
    blas_before = {
        lib.filepath: lib.num_threads
        for lib in ThreadpoolController().select(threading_layer="pthreads").lib_controllers
    }
    assert sorted(table) == sorted(leaves(Settings)), "give every setting a value and a reader"
    monkeypatch.chdir(tmp_path)  # no .env of the checkout
    for leaf, (env, _want) in table.items():
        monkeypatch.setenv("PCAN_" + leaf.upper().replace(".", "__"), env)
    captured = {}
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: captured.update(app=app, **kw))
    root = logging.getLogger()
    saved = root.level, list(root.handlers)
    try:
        result = CliRunner().invoke(cli, ["serve", "--no-json-logs"])
        assert result.exit_code == 0, result.output
        got = {"log_level": logging.getLevelName(root.level)}
    finally:
        root.setLevel(saved[0])
        root.handlers[:] = saved[1]
    app = captured["app"]
    assert captured["log_level"] == "warning"
    got["api.host"], got["api.port"] = captured["host"], captured["port"]
    got["api.keep_alive_timeout_s"] = captured["timeout_keep_alive"]
    got["api.max_header_bytes"] = captured["h11_max_incomplete_event_size"]
    got["api.trust_forwarded"] = captured["proxy_headers"]
    got["api.forwarded_allow_ips"] = captured["forwarded_allow_ips"]
    proto = captured["http"]
    got["api.header_timeout_s"], got["api.max_connections"] = (
        proto.header_timeout_s,
        proto.max_connections,
    )
    assert captured["limit_concurrency"] == proto.max_connections

    with TestClient(app) as c:
        pipeline = app.state.pipeline
        assert pipeline is not None, app.state.not_ready_reason
        engine, index = pipeline.engine, pipeline.index
        got["model.path"], got["model.threads"] = engine.model_path, engine.threads
        from service.factory import get_rollout

        got["model.rollout_dir"] = get_rollout(app.state.settings, pipeline).models_dir
        got["model.max_batch"] = engine.max_batch
        got["model.engine"] = engine.requested_engine
        got["model.precision"] = engine.requested_precision
        got["model.compile_cache"] = engine.cache_dir is not None
        got["model.cache_dir"] = engine.cache_dir
        got["model.fold_bn"] = engine.fold_bn
        got["model.long_max"] = engine.long_max
        got["model.tile_max"] = engine.tile_max
        # asked of OpenBLAS, and what it runs now (it may cap a raise above its start count;
        # tests/api/test_blas_threads.py checks the effect with counts it can take)
        requested, running = app.state.blas_threads
        got["api.blas_threads"] = requested
        blas = ThreadpoolController().select(threading_layer="pthreads").lib_controllers
        assert running and [lib.num_threads for lib in blas] == running
        assert all(1 <= n <= requested for n in running)
        for lib in blas:  # the rest of the test session as it was
            lib.set_num_threads(blas_before.get(lib.filepath, lib.num_threads))
        # auto measured the candidates: ONNX Runtime fp32 at least, only fp32 ones
        assert engine.candidates and {c.precision for c in engine.candidates} == {"fp32"}
        info = c.get("/v1/info", headers={"X-API-Key": R}).json()["engine"]
        assert info["engine"] == engine.engine_name and info["requested"]["engine"] == "auto"
        # measured at this first start and recorded in the cache folder for the next one
        assert info["choice"]["cached"] is False
        assert info["choice"]["record"].startswith(str(tmp_path / "reach-compiled"))
        assert f'pcan_model_engine_info{{engine="{engine.engine_name}"' in c.get("/metrics").text
        params = pipeline.preprocess_params
        for leaf in table:
            if leaf.startswith("preprocess.") and leaf != "preprocess.seed":
                got[leaf] = getattr(params, leaf.split(".", 1)[1])
        got["preprocess.seed"] = pipeline.seed
        assert c.get("/v1/info", headers={"X-API-Key": R}).json()["settings"]["preprocess"] == {
            **{k.split(".", 1)[1]: v[1] for k, v in table.items() if k.startswith("preprocess.")},
            "crop_box_m": BOX,
            "num_points": engine.num_points,
        }
        store = index._store
        got["index.backend"] = index.backend
        got["index.data_dir"], got["index.kind"] = index.data_dir, store.kind
        got["index.hnsw_m"], got["index.ef_search"] = store.hnsw_m, store.ef_search
        got["index.ivf_nprobe"] = store.ivf_nprobe
        got["index.threads"], got["index.checkpoint_every"] = store.threads, index.checkpoint_every
        got["api.max_points"] = pipeline.max_points
        catalog = index.catalog
        got["catalog.url"], got["catalog.timeout_s"] = catalog.url, catalog.timeout_s
        got["catalog.pool_size"] = catalog._pool.max_size
        got["catalog.poll_s"] = index.poll_s
        assert index._tail_thread is not None and index._tail_thread.is_alive()
        adm = app.state.admission
        got["api.request_timeout_s"] = adm.request_timeout_s
        got["api.queue_timeout_s"] = adm.queue_timeout_s
        got["api.bulk_nice"] = adm.bulk_nice
        got["api.worker_threads"] = adm.pools["query"].slots
        assert engine.streams == adm.pools["query"].slots  # a model call for each slot
        assert app.state.cpu_limiter.total_tokens == adm.pools["query"].slots
        got["api.query_queue"] = adm.pools["query"].queue
        got["api.ingest_slots"] = adm.pools["ingest"].slots
        got["api.ingest_queue"] = adm.pools["ingest"].queue
        got["api.bulk_slots"] = adm.pools["bulk"].slots
        got["api.bulk_queue"] = adm.pools["bulk"].queue
        got["api.max_body_bytes"] = middleware(app, BodyLimitMiddleware).max_bytes
        got["api.body_timeout_s"] = middleware(app, BodyTimeoutMiddleware).timeout_s
        gz = middleware(app, GZipMiddleware)
        got["api.gzip_min_bytes"], got["api.gzip_level"] = gz.minimum_size, gz.compresslevel
        assert proto.drain_timeout_s == got["api.body_timeout_s"]
        failures = middleware(app, AuthGateMiddleware).failures
        got["auth.max_failures"] = failures.max_failures
        got["auth.failure_window_s"] = failures.window_s

        # behaviours only these values explain
        assert c.get("/v1/info").status_code == 401
        got["auth.read_keys"] = R if c.get("/v1/info", headers={"X-API-Key": R}).is_success else 0
        admin = c.get("/v1/admin/reindex", headers={"X-API-Key": A})
        assert c.get("/v1/admin/reindex", headers={"X-API-Key": W}).status_code == 403
        got["auth.admin_keys"] = A if admin.status_code == 200 else admin.text
        files = {"file": ("a.bin", pnv_bytes(1), "application/octet-stream")}
        assert c.post("/v1/submaps", files=files, headers={"X-API-Key": W}).status_code == 404
        made = c.post("/v1/maps", json={"name": "reach"}, headers={"X-API-Key": W})
        assert made.status_code == 201, made.text
        r = c.post(
            "/v1/submaps",
            data={"id": "a", "format": "pnv-bin"},
            files=files,
            headers={"X-API-Key": W},
        )
        assert r.status_code == 201, r.text
        got["auth.write_keys"] = W
        got["api.default_map"] = index.get("a").map  # the unscoped route wrote into that map
        got["index.store_clouds"] = index.catalog.get_cloud("a") is not None
        q = {"file": ("q.bin", pnv_bytes(1), "application/octet-stream")}
        ok = c.post(
            "/v1/query", data={"top_k": 7, "format": "pnv-bin"}, files=q, headers={"X-API-Key": R}
        )
        over = c.post(
            "/v1/query", data={"top_k": 8, "format": "pnv-bin"}, files=q, headers={"X-API-Key": R}
        )
        assert ok.status_code == 200 and over.status_code == 422, (ok.text, over.text)
        got["api.max_top_k"] = 7
        before = c.get("/v1/maps", headers={"X-API-Key": R}).json()["total"]
        made = [c.post("/v1/maps", json={"name": f"cap{i}"}, headers={"X-API-Key": W}).status_code
                for i in range(3)]  # fmt: skip
        assert made == [201] * (3 - before) + [409] * before, (before, made)
        got["index.max_maps"] = c.get("/v1/maps", headers={"X-API-Key": R}).json()["total"]
        vp = pipeline.verify_params
        got["verify.min_score"], got["verify.inlier_m"] = vp.min_score, vp.inlier_m
        got["verify.threads"] = vp.threads
        for leaf in ("min_overlap_score", "min_overlap_fraction", "min_overlap_m2",
                     "min_tight_score", "min_axis_m", "min_extent_m", "max_filler_share",
                     "max_scatter", "max_descriptor_distance"):  # fmt: skip
            got[f"verify.{leaf}"] = getattr(vp, leaf)
        # the confidence model read from that file: its meta says which one
        got["verify.confidence"] = (
            table["verify.confidence"][1] if pipeline.confidence.meta.get("reach") else None
        )
        got["verify.mode"] = ok.json()["verification"]["status"]  # the default when unset
        h = {"X-API-Key": R}
        v = c.post("/v1/query", data={"format": "pnv-bin", "verify": "auto"}, files=q, headers=h)
        got["verify.top"] = v.json()["verification"]["top"]
        v9 = c.post("/v1/query", data={"format": "pnv-bin", "verify_top": 9}, files=q, headers=h)
        v10 = c.post("/v1/query", data={"format": "pnv-bin", "verify_top": 10}, files=q, headers=h)
        assert v9.status_code == 200 and v10.status_code == 422, (v9.text, v10.text)
        got["verify.max_top"] = 9

    got.update(milvus_leaves(monkeypatch, tmp_path))
    missing = [leaf for leaf in table if leaf not in got]
    assert not missing, f"no reader for {missing}"
    wrong = {
        k: (got[k], want)
        for k, (_env, want) in table.items()
        if got[k] != want or type(got[k]) is not type(want)
    }
    assert not wrong, wrong


def milvus_leaves(monkeypatch, tmp_path: Path) -> dict[str, object]:
    """The index.milvus_* leaves as a Milvus map index built from the environment holds them."""
    from service.factory import get_index
    from service.index.milvus_index import MilvusMapIndex

    monkeypatch.setenv("PCAN_INDEX__BACKEND", "milvus")
    monkeypatch.setenv("PCAN_INDEX__DATA_DIR", str(tmp_path / "reach-milvus"))  # its own catalog
    monkeypatch.delenv("PCAN_CATALOG__URL")  # (SQLite: the serve run's PostgreSQL holds a submap)
    index = get_index(Settings(), model_sha="c" * 64, dim=256)  # Milvus Lite at milvus_uri
    try:
        assert isinstance(index, MilvusMapIndex)
        store = index._store
        params = index._milvus_args
        return {
            "index.milvus_uri": store.uri,
            "index.milvus_token": params["token"],
            "index.milvus_collection_prefix": store.prefix,
            "index.milvus_index": store.kind,
            "index.milvus_index_params": store.index_params,
            "index.milvus_search_params": store.search_params,
            "index.milvus_timeout_s": store.timeout_s,
            "index.milvus_search_consistency": store.search_consistency,
        }
    finally:
        index.close()


def test_preprocessing_comes_from_the_manifest_and_settings_only_override(monkeypatch) -> None:
    import dataclasses

    from service.factory import get_preprocess
    from service.model.manifest import load_manifest
    from service.pointcloud.preprocess import PreprocessParams
    from service.settings import DEMO_MODEL

    manifest = load_manifest(DEMO_MODEL)
    # the demo manifest predates height_std_min: its default (off) fills in
    block = {
        "height_std_min": None,
        **manifest.preprocess,
        "crop_box_m": tuple(manifest.preprocess["crop_box_m"]),
    }
    assert dataclasses.asdict(get_preprocess(Settings(), manifest)) == block
    monkeypatch.setenv("PCAN_PREPROCESS__CROP_BOX_M", "null")  # an explicit null: off
    monkeypatch.setenv("PCAN_PREPROCESS__MIN_POINTS", "2048")
    params = get_preprocess(Settings(), manifest)
    assert params == PreprocessParams(**{**block, "crop_box_m": None, "min_points": 2048})
