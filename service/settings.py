"""One settings tree for the service (pydantic-settings, env prefix ``PCAN_``, ``__`` for nesting).

Example: ``PCAN_MODEL__THREADS=2``, ``PCAN_INDEX__KIND=hnsw``, ``PCAN_AUTH__WRITE_KEYS='["k1"]'``.
Stage classes take plain arguments; small factories turn these sections into them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

DEMO_MODEL = Path(__file__).resolve().parent / "model" / "demo" / "model.onnx"


class ModelSettings(BaseModel):
    path: Path = Field(DEMO_MODEL, description="ONNX model; manifest.json must sit beside it.")
    # POST /v1/admin/reindex loads only models under this folder, so an admin request cannot
    # probe which files exist elsewhere on the server. None: the folder
    # that holds the serving model's folder (service/model for the demo).
    rollout_dir: Path | None = Field(
        None, description="Online rollouts load models from under this folder only."
    )
    threads: int = Field(
        1,
        ge=1,
        le=256,
        description="ONNX Runtime intra-op threads per request (explicit; see api.worker_threads).",
    )
    max_batch: int = Field(8, ge=1, le=256, description="Largest batch sent to the model.")
    engine: Literal["auto", "onnxruntime", "openvino"] = Field(
        "auto",
        description="auto: time every engine / precision this CPU offers at the first start and "
        "keep the fastest that passes the parity gate (cosine >= 0.999 to ONNX Runtime, same "
        "top-1); the choice is recorded in the compiled-model cache, and a later start with the "
        "same model, CPU, runtimes and settings serves it after the gate on it alone (no timing).",
    )
    precision: Literal["auto", "fp32", "bf16", "int8"] = Field(
        "auto", description="auto: every precision the engine runs natively here."
    )
    compile_cache: bool = Field(
        True,
        description="Keep OpenVINO's compiled models (one folder per model sha + engine + "
        "precision + CPU), the int8 graph and auto's engine choice, and read them at the next "
        "start instead of compiling, quantising and measuring again.",
    )
    cache_dir: Path | None = Field(
        None, description="Folder of the compiled-model cache (null: <index.data_dir>/compiled)."
    )
    fold_bn: bool = Field(
        True,
        description="Fold the model's BatchNormalizations into its MatMul weights in memory at "
        "load (the file and its sha unchanged) for the engines it measured faster on "
        "(OpenVINO; ONNX Runtime runs the file as stored), behind the parity gate.",
    )
    long_max: bool = Field(
        True,
        description="Run the model's long max-pools (the T-Nets' max over every point) as short "
        "ReduceMax stages, in memory at load, for the engines it measured faster on (ONNX "
        "Runtime); bit-identical values, behind the parity gate.",
    )
    tile_max: bool = Field(
        True,
        description="Run the T-Nets' 1024-wide layer and its max over the points tile by tile "
        "(16 tiles of 256 points), in memory at load, for the engines it measured faster on "
        "(OpenVINO), behind the parity gate.",
    )


class PreprocessSettings(BaseModel):
    """Overrides of the model manifest's ``preprocess`` block (``PreprocessParams``' fields).

    A field left unset takes the manifest's value (what the model was exported with); a set field
    wins, ``null`` included where null means "off" (``crop_radius_m``, ``crop_box_m``,
    ``ground_max_tilt_deg``, ``ground_seed_cell_m``): ``PCAN_PREPROCESS__CROP_RADIUS_M=null``.
    ``num_points`` is the model's input size (``manifest.num_points``), not a setting. The
    effective values are logged at start and shown in ``/v1/info`` (``preprocess``).
    """

    crop_radius_m: float | None = Field(
        None, gt=0, description="XY crop radius around the sensor (null: off)."
    )
    crop_box_m: tuple[float, float, float, float, float, float] | None = Field(
        None, description="Crop box xmin, xmax, ymin, ymax, zmin, zmax in metres (null: off)."
    )
    ground: Literal["ransac", "ransac_tiles", "none"] | None = Field(
        None, description="ransac, ransac_tiles (one plane per xy tile) or none."
    )
    ground_threshold_m: float | None = Field(None, gt=0, description="Ground inlier band.")
    ransac_iterations: int | None = Field(None, ge=1, description="RANSAC hypotheses.")
    ground_max_tilt_deg: float | None = Field(
        None,
        ge=0,
        le=90,
        description="Only ground planes within this angle of horizontal (null: any).",
    )
    ground_below_penalty: float | None = Field(
        None, ge=0, description="Plane score = inliers - this x points below the plane."
    )
    ground_seed_cell_m: float | None = Field(
        None,
        gt=0,
        description="Half the hypotheses from the lowest point per xy cell of this size "
        "(null: off).",
    )
    ransac_score_points: int | None = Field(
        None, ge=1, description="Hypotheses are scored on this many random points."
    )
    ground_tile_m: float | None = Field(None, gt=0, description="ransac_tiles: the tile side.")
    ground_tile_max_offset_m: float | None = Field(
        None,
        gt=0,
        description="ransac_tiles: a tile plane this far from the global one is refused.",
    )
    leaf_start_m: float | None = Field(
        None, gt=0, description="First voxel leaf size of the search for num_points."
    )
    leaf_step_m: float | None = Field(None, gt=0, description="Voxel leaf grid step.")
    min_points: int | None = Field(
        None, ge=16, description="Fewest usable points after crop/ground."
    )
    mean_radius: float | None = Field(
        None, gt=0, lt=1, description="Mean distance to the centroid after normalising."
    )
    flip_sign: bool | None = Field(
        None, description="Negate the coordinates, as the benchmark's submaps are."
    )
    height_std_min: float | None = Field(
        None,
        gt=0,
        lt=1,
        description="A floor on the prepared cloud's height spread: a flatter cloud's z is "
        "stretched up to it (single 64-beam sweeps; null: off).",
    )
    kdtree_workers: int | None = Field(
        None, ge=-1, le=256, description="Threads of the input -> kept point query (-1: all cores)."
    )
    seed: int = Field(0, description="Seed of the random fill (deterministic answers).")

    def overrides(self) -> dict[str, Any]:
        """The ``PreprocessParams`` fields these settings set (unset and None: the manifest's)."""
        out = {}
        for name in self.model_fields_set - {"seed"}:
            value = getattr(self, name)
            if value is not None or name in NULLABLE_PREPROCESS:
                out[name] = value
        return out


# PreprocessParams fields where None is a value ("off"), so an explicit null overrides
NULLABLE_PREPROCESS = frozenset(
    {"crop_radius_m", "crop_box_m", "ground_max_tilt_deg", "ground_seed_cell_m", "height_std_min"}
)


MILVUS_INDEXES = ("FLAT", "IVF_FLAT", "IVF_SQ8", "IVF_PQ", "HNSW", "SCANN", "DISKANN", "AUTOINDEX")
MILVUS_URI_SCHEMES = ("http://", "https://", "tcp://")


class IndexSettings(BaseModel):
    data_dir: Path = Field(Path("data/service"), description="SQLite catalog + faiss checkpoint.")
    # 1000 maps made a 378 kB GET /v1/maps: a cap, and the list pages
    max_maps: int = Field(1000, ge=1, le=1_000_000, description="Named maps at most (409 beyond).")
    backend: Literal["faiss", "milvus"] = Field(
        "faiss",
        description="Vector index: faiss in process (kind, hnsw_m, ...) or Milvus (milvus_*); "
        "the catalog stays the truth either way.",
    )
    kind: Literal["flat", "hnsw", "ivf"] = Field(
        "flat",
        description="flat (exact), hnsw (maps of about 1e5 submaps and up) or ivf (IVF-flat, "
        "about 4 sqrt(n) lists retrained as the map doubles); bench/RESULTS.md has the speeds.",
    )
    hnsw_m: int = Field(
        32,
        ge=4,
        le=128,
        description="HNSW graph degree (applies to stored maps at the next start).",
    )
    ef_search: int = Field(
        256, ge=1, description="hnsw: search breadth (256: recall@1 of revisits 0.995 at 1e6)."
    )
    ivf_nprobe: int = Field(
        32, ge=1, le=1 << 20, description="ivf: inverted lists searched (of about 4 sqrt(n))."
    )
    threads: int = Field(1, ge=1, le=256, description="faiss OpenMP threads (explicit).")
    checkpoint_every: int = Field(1000, ge=1, description="Changes between index checkpoints.")
    store_clouds: bool = Field(True, description="Keep prepared clouds so `pcan reindex` works.")
    # backend=milvus (service/index/milvus_store.py)
    milvus_uri: str = Field(
        "",
        description="A file path ending in .db runs Milvus Lite in this process; "
        "http(s)://host:19530 is a Milvus standalone or cluster. Empty: "
        "<data_dir>/vectors.milvus.db.",
    )
    milvus_token: SecretStr = Field(
        SecretStr(""), description="Milvus server token ('user:password' or an API key)."
    )
    milvus_collection_prefix: str = Field(
        "pcan",
        pattern=r"^[A-Za-z][A-Za-z0-9_]{0,31}$",
        description="Collections are <prefix>_map_<map> (one per map) and <prefix>_meta.",
    )
    milvus_index: Literal[MILVUS_INDEXES] = Field(  # type: ignore[valid-type]
        "FLAT", description="Milvus index type (Milvus Lite: FLAT, IVF_FLAT, AUTOINDEX)."
    )
    milvus_index_params: dict[str, int | float | str] = Field(
        default_factory=dict, description='Index build parameters, e.g. {"nlist": 1024}.'
    )
    milvus_search_params: dict[str, int | float | str] = Field(
        default_factory=dict, description='Search parameters, e.g. {"nprobe": 32}.'
    )
    milvus_timeout_s: float = Field(
        10.0, gt=0, le=3600, description="Deadline of one Milvus call (retries included)."
    )
    milvus_search_consistency: Literal["Strong", "Session", "Bounded", "Eventually"] = Field(
        "Session",
        description="Consistency of searches. Session: a search waits only for this process's "
        "own writes (a replica re-applies every logged change, so another replica's write is "
        "seen after its next poll); Strong waits for the server's time tick on every search "
        "(~100 ms on a 2.3 server).",
    )

    @field_validator("milvus_uri")
    @classmethod
    def _milvus_uri(cls, value: str) -> str:
        value = value.strip()
        if value and not (value.lower().startswith(MILVUS_URI_SCHEMES) or value.endswith(".db")):
            raise ValueError(
                "milvus_uri must be empty, a Milvus Lite file path ending in .db, or a server "
                f"address starting with one of {', '.join(MILVUS_URI_SCHEMES)}; got {value!r}"
            )
        return value


class CatalogSettings(BaseModel):
    """Where the catalog (the truth: ids, metadata, descriptors, clouds, change log) lives."""

    url: str = Field(
        "",
        description="Empty: SQLite in index.data_dir (one process). postgresql://user@host/db: "
        "a PostgreSQL catalog several `pcan serve` replicas share (each with its own data_dir).",
        pattern=r"^(|postgres(ql)?://.*)$",
    )
    pool_size: int = Field(4, ge=1, le=256, description="PostgreSQL connections per process.")
    timeout_s: float = Field(
        5.0, gt=0, le=300, description="Longest wait for a PostgreSQL connection; then 503."
    )
    poll_s: float = Field(
        0.5,
        ge=0,
        le=3600,
        description="PostgreSQL: how often a replica replays changes other replicas committed "
        "into its vector index (0: only on its own writes).",
    )


class ApiSettings(BaseModel):
    host: str = Field("127.0.0.1", description="Bind address.")
    port: int = Field(8000, ge=1, le=65535, description="Bind port.")
    max_body_bytes: int = Field(32 * 1024 * 1024, ge=1024, description="Enforced while reading.")
    max_points: int = Field(
        2_000_000, ge=4096, description="Most points in one uploaded cloud (more: 413)."
    )
    max_top_k: int = Field(100, ge=1, description="Largest top_k a query may ask.")
    request_timeout_s: float = Field(
        30.0, gt=0, description="A request running longer answers 504."
    )
    # X-Forwarded-For / X-Forwarded-Proto: uvicorn trusts them from 127.0.0.1 by default, so any
    # local client could pick its address for the wrong-key limiter. Off
    # here: set it on behind a reverse proxy, with that proxy's address in forwarded_allow_ips.
    trust_forwarded: bool = Field(
        False, description="Take the client address from X-Forwarded-For (behind a proxy)."
    )
    forwarded_allow_ips: str = Field(
        "127.0.0.1",
        max_length=4096,
        description="With trust_forwarded: the proxies (comma-separated IPs or CIDRs) trusted.",
    )
    # bench.serving on 2 cores: 1 ORT thread x 2 workers gives the most queries/s (17.1 at 8
    # clients vs 13.7 for 2 x 8); a lone client is faster with 2 ORT threads (77 vs 114 ms).
    worker_threads: int = Field(
        2, ge=1, le=256, description="Concurrent CPU-bound requests (about one per core)."
    )
    # bench.preprocess on 2 cores: the ground fit of a raw KITTI scan took 27 ms CPU with one
    # OpenBLAS thread against 42 ms with two (the same bytes); its products are tiny.
    blas_threads: int = Field(
        1,
        ge=1,
        le=256,
        description="OpenBLAS threads of the whole process (NumPy / SciPy: ground fit, "
        "registration), set at start; requests already run in parallel on the worker threads.",
    )
    # Admission control (service/api/admission.py): queries run in worker_threads slots with
    # query_queue waiting; beyond that 503 + Retry-After at once, before the body is read.
    # bench.load --overload, 16 clients on 2 workers: queue 1 gave accepted p99 303 ms (2.15x
    # unloaded), queue 2 333 ms (2.37x), unbounded 1147 ms (8.2x), at the same throughput.
    query_queue: int = Field(
        1, ge=0, le=10_000, description="Queries that may wait for a worker; more get 503."
    )
    ingest_slots: int = Field(1, ge=1, le=256, description="Single-submap writes run at once.")
    ingest_queue: int = Field(4, ge=0, le=10_000, description="Writes that may wait; more: 503.")
    bulk_slots: int = Field(1, ge=1, le=16, description="Bulk ingests run at once (own thread).")
    bulk_queue: int = Field(0, ge=0, le=100, description="Bulk ingests that may wait; more: 429.")
    bulk_nice: int = Field(
        10, ge=0, le=19, description="Nice value added to the bulk ingest thread (0: none)."
    )
    queue_timeout_s: float = Field(
        10.0, gt=0, description="Longest wait in an admission queue before 503."
    )
    # Slow and too many clients (uvicorn + service/commands/serve.py + BodyTimeoutMiddleware).
    max_connections: int = Field(
        256,
        ge=2,
        le=100_000,
        description="Open connections; at this many new requests get 503 (uvicorn "
        "limit_concurrency) and further connections are answered 503 and closed at once.",
    )
    header_timeout_s: float = Field(
        10.0,
        gt=0,
        description="Time from a connection's (or request's) first byte to its full headers.",
    )
    body_timeout_s: float = Field(
        15.0, gt=0, description="Longest wait for the next request body chunk; then 408 and close."
    )
    keep_alive_timeout_s: int = Field(5, ge=1, le=3600, description="Idle keep-alive connections.")
    max_header_bytes: int = Field(
        16 * 1024, ge=1024, le=1 << 20, description="Request line + headers (h11's limit)."
    )
    # gzip of answers for clients that send Accept-Encoding: gzip (binary attention is not)
    gzip_min_bytes: int = Field(
        1024, ge=0, le=1 << 30, description="Answers at least this large are gzipped."
    )
    gzip_level: int = Field(5, ge=0, le=9, description="zlib level of gzipped answers; 0: off.")
    default_map: str = Field(
        "default",
        pattern=r"^[a-z0-9][a-z0-9_-]{0,63}$",
        description="The map the routes without /v1/maps/{map} serve (/v1/query, /v1/submaps); "
        "`pcan serve --demo` makes it `oxford` unless set.",
    )


class AuthSettings(BaseModel):
    write_keys: list[SecretStr] = Field(
        default_factory=list, description="Keys allowed to change the map (and to query)."
    )
    read_keys: list[SecretStr] = Field(
        default_factory=list, description="Keys allowed to query. Empty: queries need no key."
    )
    admin_keys: list[SecretStr] = Field(
        default_factory=list,
        description="Keys allowed to use the admin routes (/v1/admin/...: online model "
        "rollout), and only those. Empty: the admin routes are disabled.",
    )
    max_failures: int = Field(
        20,
        ge=1,
        description="Wrong keys one client address may present per failure_window_s before "
        "its requests to protected routes answer 429 (behind a proxy: the proxy's address).",
    )
    failure_window_s: float = Field(60.0, gt=0, description="Window of max_failures.")


class VerifySettings(BaseModel):
    """Geometric verification of the top matches (``service/pointcloud/registration.py``)."""

    mode: Literal["auto", "on", "off"] = Field(
        "auto",
        description="Default of a query's `verify`: auto = when the query and the candidates "
        "have metric clouds; on = also refuse (422) a query that cannot be verified; off.",
    )
    top: int = Field(5, ge=1, le=50, description="Default of a query's `verify_top`.")
    max_top: int = Field(20, ge=1, le=200, description="Largest `verify_top` a query may ask.")
    min_score: float = Field(
        0.45,
        ge=0,
        le=1,
        description="A candidate is verified when this fraction of the query's points lies "
        "within inlier_m of it after alignment (0.45: 100 % precision on the Oxford queries).",
    )
    inlier_m: float = Field(
        0.5,
        gt=0,
        le=10,
        description="A query point within this of the candidate after alignment is an inlier.",
    )
    min_overlap_score: float = Field(
        0.65,
        ge=0,
        le=1,
        description="A candidate also verifies when this fraction of the query points on its "
        "footprint are inliers (a partial overlap) and the overlap is big enough "
        "(min_overlap_fraction, min_overlap_m2). 0.65 lies above every wrong candidate "
        "measured (Oxford: 0.52, a synthetic-town scan on Oxford: 0.59).",
    )
    min_overlap_fraction: float = Field(
        0.5,
        ge=0,
        le=1,
        description="A partial overlap counts when the query points on the candidate's "
        "footprint are at least this share of the query.",
    )
    min_tight_score: float = Field(
        0.22,
        ge=0,
        le=1,
        description="A verified candidate also has this fraction of the query points within "
        "0.25 m after alignment (right Oxford alignments: >= 0.24; wrong ones, a half-scale "
        "street on another street included: <= 0.18).",
    )
    min_overlap_m2: float = Field(
        100.0, ge=0, description="... and the overlap covers at least this area (m^2)."
    )
    min_axis_m: float = Field(
        1.0,
        ge=0,
        description="A query whose kept cloud spans less along a principal axis (a line, a "
        "pole, a plane) is unverifiable.",
    )
    min_extent_m: float = Field(
        10.0,
        ge=0,
        description="A query whose kept cloud spans less along its longest principal axis is "
        "unverifiable (the Oxford submaps span >= 23 m, a cropped scan 20-50 m; a float64 file "
        "read as float32 about 6 m).",
    )
    max_filler_share: float = Field(
        0.5, ge=0, le=1, description="A query with more filler points is unverifiable."
    )
    max_scatter: float = Field(
        0.135,
        ge=0,
        le=1,
        description="A query whose kept points fill a volume rather than lie on surfaces "
        "(median surface variation above this; uniform noise: 0.145-0.18, the real Oxford "
        "and KITTI scans here <= 0.125) is unverifiable.",
    )
    max_descriptor_distance: float | None = Field(
        None,
        gt=0,
        le=2,
        description="A query whose nearest map descriptor is farther is unverifiable (outside "
        "the model's training distribution). Unset: the value in the model's confidence.json, "
        "else 1.0.",
    )
    confidence: Path | None = Field(
        None,
        description="The calibrated confidence model (JSON, `pcan calibrate`). Unset: "
        "confidence.json beside the model, when there is one; without one `confidence` is null.",
    )
    threads: int = Field(1, ge=1, le=64, description="Threads of one verification (explicit).")


class Settings(BaseSettings):
    model_config = SettingsConfigDict(
        env_prefix="PCAN_",
        env_nested_delimiter="__",
        env_file=".env",
        extra="ignore",
        env_parse_none_str="null",
    )

    model: ModelSettings = ModelSettings()
    preprocess: PreprocessSettings = PreprocessSettings()
    index: IndexSettings = IndexSettings()
    catalog: CatalogSettings = CatalogSettings()
    api: ApiSettings = ApiSettings()
    auth: AuthSettings = AuthSettings()
    verify: VerifySettings = VerifySettings()
    log_level: str = "INFO"

    def public_dict(self) -> dict:
        """Settings without secrets (for /v1/info and start-up logs)."""
        data = self.model_dump(mode="json")
        if self.catalog.url:
            from service.redaction import redact_url

            data["catalog"]["url"] = redact_url(self.catalog.url)
        data["auth"] = {
            "write_keys": len(self.auth.write_keys),
            "read_keys": len(self.auth.read_keys),
            "admin_keys": len(self.auth.admin_keys),
        }
        return data


def _type_text(annotation: Any) -> str:
    text = getattr(annotation, "__name__", None) if isinstance(annotation, type) else None
    text = text or str(annotation).replace("typing.", "").replace("pathlib.", "")
    return text.replace("pydantic.types.", "").replace("NoneType", "None")


def _default_text(value: Any) -> str:
    if isinstance(value, Path) and value == DEMO_MODEL:
        return "service/model/demo/model.onnx"
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(str(v) for v in value) + "]"
    return str(value)


def settings_markdown() -> str:
    """service/docs/configuration.md: every setting with its variable, type, default and
    meaning, from the models above (``pcan settings --markdown``; a test keeps it in step)."""
    cell = lambda s: str(s).replace("|", "\\|").replace("\n", " ")  # noqa: E731
    lines = [
        "# Configuration",
        "",
        "Generated from `service/settings.py` by `pcan settings --markdown --out "
        "service/docs/configuration.md`; do not edit by hand (`make test` checks it is current).",
        "",
        "One settings tree (pydantic-settings): environment variables with the `PCAN_` prefix "
        "and `__` between section and field, or a `.env` file. Lists and null are JSON: "
        "`PCAN_AUTH__WRITE_KEYS='[\"k1\"]'`, `PCAN_PREPROCESS__CROP_RADIUS_M=null`. "
        "`pcan settings` prints the effective values (secrets counted, not shown).",
        "",
        "| variable | type | default | meaning |",
        "|---|---|---|---|",
        f"| `PCAN_LOG_LEVEL` | str | `{Settings.model_fields['log_level'].default}` | "
        "Log level of the service and the CLI. |",
    ]
    for section, field in Settings.model_fields.items():
        model = field.annotation
        if not isinstance(model, type) or not issubclass(model, BaseModel):
            continue
        doc = (model.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
        if doc:
            lines.append(f"| **{section}** | | | {cell(doc)} |")
        for name, f in model.model_fields.items():
            default = f.default
            shown = "manifest" if section == "preprocess" else _default_text(default)
            lines.append(
                f"| `PCAN_{section.upper()}__{name.upper()}` | {cell(_type_text(f.annotation))} "
                f"| `{cell(shown)}` | {cell(f.description or '')} |"
            )
    return "\n".join(lines) + "\n"
