"""Stage factories: ``Settings`` -> engine, map index, preprocessing, pipeline.

The one place where settings become objects, used by ``pcan serve``, ``pcan reindex``, the
benchmarks and the tests, so a setting that exists reaches the code (tests/test_settings_reach.py
checks every leaf). Preprocessing starts from the model manifest's ``preprocess`` block (what
the model was exported with); ``PCAN_PREPROCESS__*`` settings only override.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

from service.settings import Settings

if TYPE_CHECKING:
    from service.confidence import ConfidenceModel
    from service.index.map_index import MapIndex
    from service.model.engine import Engine
    from service.model.manifest import Manifest
    from service.pipeline import Pipeline
    from service.pointcloud.preprocess import PreprocessParams
    from service.pointcloud.registration import VerifyParams

log = logging.getLogger(__name__)


def set_blas_threads(threads: int) -> list[int]:
    """OpenBLAS threads of NumPy and SciPy (threadpoolctl), for the whole process, once at start.

    Process-wide and constant, so a result never depends on which other request was running;
    the ground fit's BLAS calls give the same bytes at any thread count (tests/pointcloud).
    Only the pthreads builds (NumPy's, SciPy's): faiss's OpenMP build follows its own
    ``PCAN_INDEX__THREADS``. Returns each library's thread count after (OpenBLAS may cap a
    raise above the count it started with)."""
    from threadpoolctl import ThreadpoolController

    blas = ThreadpoolController().select(threading_layer="pthreads")
    blas.limit(limits=threads)
    got = [lib.num_threads for lib in blas.lib_controllers]
    log.info("BLAS threads: %d requested, %s in %d libraries", threads, got, len(got))
    return got


def get_engine(settings: Settings, *, warmup: bool = True) -> Engine:
    """The ONNX engine of ``settings.model``."""
    from service.model.engine import Engine

    m = settings.model
    cache_dir = None
    if m.compile_cache:
        cache_dir = m.cache_dir if m.cache_dir is not None else settings.index.data_dir / "compiled"
    return Engine(
        m.path,
        threads=m.threads,
        max_batch=m.max_batch,
        warmup=warmup,
        engine=m.engine,
        precision=m.precision,
        cache_dir=cache_dir,
        fold_bn=m.fold_bn,
        long_max=m.long_max,
        tile_max=m.tile_max,
        streams=settings.api.worker_threads,  # the most model calls that run at once
    )


def get_index(settings: Settings, *, model_sha: str, dim: int, open: bool = True) -> MapIndex:
    """The map index of ``settings.index`` for a model (opened unless ``open=False``)."""
    from service.index.map_index import MapIndex

    s = settings.index
    catalog = {
        "catalog_url": settings.catalog.url,
        "catalog_pool": settings.catalog.pool_size,
        "catalog_timeout_s": settings.catalog.timeout_s,
        "poll_s": settings.catalog.poll_s,
    }
    if s.backend == "milvus":
        from service.index.milvus_index import MilvusMapIndex

        index: MapIndex = MilvusMapIndex(
            s.data_dir,
            model_sha=model_sha,
            dim=dim,
            uri=s.milvus_uri,
            token=s.milvus_token.get_secret_value(),
            prefix=s.milvus_collection_prefix,
            index_type=s.milvus_index,
            index_params=s.milvus_index_params,
            search_params=s.milvus_search_params,
            timeout_s=s.milvus_timeout_s,
            search_consistency=s.milvus_search_consistency,
            checkpoint_every=s.checkpoint_every,
            threads=s.threads,
            **catalog,
        )
        if open:
            index.open()
        return index
    index = MapIndex(
        s.data_dir,
        model_sha=model_sha,
        dim=dim,
        kind=s.kind,
        checkpoint_every=s.checkpoint_every,
        threads=s.threads,
        hnsw_m=s.hnsw_m,
        ef_search=s.ef_search,
        ivf_nprobe=s.ivf_nprobe,
        **catalog,
    )
    if open:
        index.open()
    return index


def manifest_preprocess(manifest: Manifest) -> dict[str, Any]:
    """The manifest's ``preprocess`` block as ``PreprocessParams`` keyword arguments."""
    from service.pointcloud.preprocess import PreprocessParams

    names = {f.name for f in dataclasses.fields(PreprocessParams)}
    block = dict(manifest.preprocess)
    unknown = sorted(set(block) - names)
    if unknown:
        log.warning("manifest preprocess keys this service does not know, ignored: %s", unknown)
    out = {k: v for k, v in block.items() if k in names}
    if out.get("crop_box_m") is not None:
        out["crop_box_m"] = tuple(float(v) for v in out["crop_box_m"])
    out["num_points"] = manifest.num_points
    return out


def get_preprocess(settings: Settings, manifest: Manifest) -> PreprocessParams:
    """The manifest's preprocessing with the settings' overrides applied."""
    from service.pointcloud.preprocess import PreprocessParams

    return PreprocessParams(**{**manifest_preprocess(manifest), **settings.preprocess.overrides()})


def get_engine_at(settings: Settings, path) -> Engine:
    """An engine of ``settings.model`` for another model file (an online rollout's)."""
    other = settings.model_copy(deep=True)
    other.model.path = path
    return get_engine(other)


def rolled_out_model(settings: Settings, engine: Engine):
    """The model an online rollout switched this data dir to, when the configured one is not
    the catalog's and that file still has the catalog's sha; else None."""
    from service.rollout import META_PATH, META_SHA

    # the configured catalog: the data dir's SQLite, or the PostgreSQL one replicas share
    index = get_index(settings, model_sha=engine.sha, dim=engine.descriptor_dim, open=False)
    try:
        path, sha = index.get_meta(META_PATH), index.get_meta(META_SHA)
        if not path or set(index.model_shas()) != {sha}:
            return None
    finally:
        index.close()
    rolled = get_engine_at(settings, path)
    if rolled.sha != sha:
        return None
    log.warning(
        "the configured model %s is not the one this data dir was rolled out to online: "
        "serving %s (sha %s); set PCAN_MODEL__PATH to it",
        settings.model.path,
        path,
        sha[:12],
    )
    return rolled


def get_rollout(settings: Settings, pipeline: Pipeline):
    """The online rollout controller of a serving pipeline."""
    from service.rollout import Rollout

    return Rollout(
        pipeline,
        lambda path: get_engine_at(settings, path),
        batch_size=settings.model.max_batch,
        store_clouds=settings.index.store_clouds,
        nice=settings.api.bulk_nice,
        models_dir=settings.model.rollout_dir or Path(settings.model.path).resolve().parent.parent,
    )


def get_pipeline(settings: Settings) -> Pipeline:
    """Load the ONNX engine and open the map index described by ``settings`` (the model an
    online rollout switched the data dir to, if the configured one is older)."""
    from service.errors import ModelMismatch
    from service.pipeline import Pipeline

    engine = get_engine(settings)
    try:
        index = get_index(settings, model_sha=engine.sha, dim=engine.descriptor_dim)
    except ModelMismatch:
        rolled = rolled_out_model(settings, engine)
        if rolled is None:
            raise
        engine = rolled
        index = get_index(settings, model_sha=engine.sha, dim=engine.descriptor_dim)
    params = get_preprocess(settings, engine.manifest)
    confidence = get_confidence(settings, engine.model_path)
    return Pipeline(
        engine,
        index,
        params,
        max_points=settings.api.max_points,
        seed=settings.preprocess.seed,
        verify_params=get_verify(settings, confidence),
        confidence=confidence,
        gate_follows_model=settings.verify.max_descriptor_distance is None,
    )


def get_confidence(settings: Settings, model_path=None) -> ConfidenceModel | None:
    """The calibrated confidence model: ``settings.verify.confidence``, else confidence.json
    beside the model (``model_path``, default ``settings.model.path``), else None (answers then
    carry no confidence)."""
    from service.confidence import ConfidenceModel

    path = settings.verify.confidence
    if path is None:
        return ConfidenceModel.beside(model_path or settings.model.path)
    return ConfidenceModel.load(path)


def get_verify(settings: Settings, confidence: ConfidenceModel | None = None) -> VerifyParams:
    """The verification parameters of ``settings.verify`` (the descriptor gate, when unset,
    from the confidence model that was fitted with it)."""
    from service.confidence import descriptor_gate
    from service.pointcloud.registration import VerifyParams

    v = settings.verify
    gate = v.max_descriptor_distance
    if gate is None:
        gate = descriptor_gate(confidence)
    return VerifyParams(
        min_score=v.min_score,
        inlier_m=v.inlier_m,
        min_overlap_score=v.min_overlap_score,
        min_overlap_fraction=v.min_overlap_fraction,
        min_overlap_m2=v.min_overlap_m2,
        min_tight_score=v.min_tight_score,
        min_axis_m=v.min_axis_m,
        min_extent_m=v.min_extent_m,
        max_filler_share=v.max_filler_share,
        max_scatter=v.max_scatter,
        max_descriptor_distance=float(gate),
        threads=v.threads,
    )


def effective_preprocess(pipeline: Pipeline) -> dict[str, Any]:
    """The preprocessing a pipeline applies (one block: /v1/info, the start-up log)."""
    out = dataclasses.asdict(pipeline.preprocess_params)
    out["seed"] = pipeline.seed
    if out["crop_box_m"] is not None:
        out["crop_box_m"] = list(out["crop_box_m"])
    return out
