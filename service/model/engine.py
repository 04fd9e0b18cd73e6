"""The model engine: prepared submaps -> (descriptors, attention), with the compiled grouping.

ONNX Runtime always loads the model (explicit intra-op threads: ORT does not see container CPU
limits; ``InferenceSession.run`` is thread-safe). ``engine="openvino"`` runs the same file on
OpenVINO's CPU plugin instead (``precision`` fp32, or bf16 where the CPU has bf16 units), after a
parity gate against ORT; ``engine="auto"`` (the settings' default) times every candidate this
CPU offers at start and keeps the fastest one that passes the gate (ORT fp32 is always a
candidate, so auto is never slower than ORT by its own measurement). The gate: descriptor cosine
>= 0.999 to ORT on the shipped example clouds and the same nearest other cloud for each of them.

``fold_bn`` names the engines whose sessions run the model with its BatchNormalizations folded
into the MatMul weights in memory (``graph_rewrite``; the file and its sha stay as they are);
``True`` means ``FOLD_BN_ENGINES``, the ones it measured faster on. ``long_max`` likewise names
the engines whose long max-pools run as short ReduceMax stages (bit-identical; ``True``:
``LONG_MAX_ENGINES``). ``tile_max`` names the engines whose T-Net max-pools run tile by tile (the
1024-wide layer and its max over 256 points at a time, so its (4096, 1024) output is never
written whole; ``TILE_MAX_ENGINES``), on the folded graph or on the file's BNs as exported. The
gate always compares with ORT on the file as stored; a rewritten ORT
session is gated too (unless its only rewrites are bit-identical ones, ``EXACT_TAGS``), and
replaced by the unrewritten one if it fails.

``streams`` is how many callers run the model at once (the service: its API workers): OpenVINO
compiles one stream of ``threads`` threads for each, as ONNX Runtime's one session serves them
side by side.

``precision="int8"`` (or ``auto`` with ``engine="auto"``) adds ONNX Runtime on a calibrated
static-int8 graph of the model, quantised at load (``quantise``: QDQ, calibrated on the demo
map's clouds; the 3 largest MatMuls with VNNI / AMX int8, the 8 largest with 7-bit weights
without), cached beside the compiled models, gated like the rest. OpenVINO int8 is refused
(``INT8_REFUSAL``).

The choice is measured once per key and recorded (``cache_dir``; ``compiled_cache.read_choice``):
the model's bytes, the CPU, the runtimes' versions, the int8 recipe, and the settings that shape
it (requested engine / precision, threads, streams, the rewrites). A later start with the same
key builds the engine the record chose, alone (its compiled model, int8 graph or rewritten graph
read from the cache too), and sends it through the gate again against ORT's descriptors of the
gate clouds kept in the record (nothing is timed). A record that cannot be read, names an engine
this start cannot build, or whose engine fails the gate now is measured again and rewritten: a
stale record costs the measurement, never a wrong graph or the start. ``engine_info()["choice"]``
says which happened. Without ``cache_dir`` every start measures.
"""

from __future__ import annotations

import dataclasses
import io
import logging
import os
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from service.errors import InvalidInput, ManifestError
from service.model import compiled_cache
from service.model.manifest import Manifest, load_manifest
from service.pointcloud.grouping import CONTRACT_INPUTS, GroupingParams, group_batch

log = logging.getLogger(__name__)

_ORT_DTYPES = {"tensor(float)": "float32", "tensor(int64)": "int64", "tensor(float16)": "float16"}
OUTPUT_NAMES = ("descriptor", "attention")
ENGINES = ("auto", "onnxruntime", "openvino")
PRECISIONS = ("auto", "fp32", "bf16", "int8")
PARITY_COSINE = 0.999
# python -m bench.engines (bench/RESULTS.md): the fold made OpenVINO fp32 1.08-1.15x and bf16
# 1.06-1.09x faster, ONNX Runtime 0.93-1.02x (it fuses the 2-D MatMul + BN pairs itself)
FOLD_BN_ENGINES = ("openvino",)
# python -m bench.engines (bench/RESULTS.md): the T-Nets' max over 4096 points in stages of 16
# made ONNX Runtime 1.2x faster at batch 1 (ReduceMax 35 -> 4 ms), OpenVINO no faster
LONG_MAX_ENGINES = ("onnxruntime",)
# python -m bench.engines (bench/RESULTS.md): the T-Nets' 1024-wide layer and max in 16 tiles of
# 256 points made folded OpenVINO fp32 1.05-1.11x faster on an AVX2 Zen 2 EPYC (bit-identical
# to the fold there). ONNX Runtime: 1.065x over long_max alone, but not bit-identical on its
# unfolded graph, so gated: +2.4 s at every start of the default engine; not by default
TILE_MAX_ENGINES = ("openvino",)
REWRITABLE = ("onnxruntime", "openvino")
EXACT_TAGS = {"long_max/1"}  # rewrites whose values are bit-identical (graph_rewrite)
_EXAMPLES = Path(__file__).resolve().parent / "demo" / "examples"
_OV_PRECISION = {"fp32": "f32", "bf16": "bf16"}
# python -m bench.int8 (bench/RESULTS.md): calibrated static QDQ of the demo model, measured
INT8_REFUSAL = (
    "int8 runs on ONNX Runtime only (precision=int8 with engine=onnxruntime or auto): on "
    "OpenVINO 2026.5 any QDQ graph, even one quantised MatMul, gave descriptor cosine 0.44-0.57 "
    "to fp32 (AVX2 EPYC and VNNI Zen 4, python -m bench.int8), far below the 0.999 gate"
)


@dataclass
class EmbedResult:
    descriptors: NDArray[np.float32]  # (B, D), L2-normalised
    attention: NDArray[np.float32]  # (B, N), in (0, 1)
    timings_ms: dict[str, float] = field(default_factory=dict)  # grouping, model


def grouping_params_from(manifest: Manifest) -> GroupingParams:
    """The grouping the model was trained with."""
    g = manifest.grouping
    if not g:
        return GroupingParams()
    return GroupingParams(
        num_centroids=int(g.get("num_centroids", 256)),
        radii=tuple(float(r) for r in g.get("radii", (0.1, 0.2, 0.4))),
        samples=tuple(int(k) for k in g.get("samples", (16, 32, 64))),
        num_interp=int(g.get("num_interp", 3)),
    )


def _check_session_against_manifest(session, manifest: Manifest) -> None:
    """Refuse a model whose real inputs/outputs differ from what its manifest claims."""
    actual_in = {i.name: i for i in session.get_inputs()}
    actual_out = {o.name: o for o in session.get_outputs()}
    for name in CONTRACT_INPUTS:
        if name not in actual_in:
            raise ManifestError(f"model has no input {name!r} (has {sorted(actual_in)})")
    for name in OUTPUT_NAMES:
        if name not in actual_out:
            raise ManifestError(f"model has no output {name!r} (has {sorted(actual_out)})")
    desc_shape = actual_out["descriptor"].shape
    if desc_shape and isinstance(desc_shape[-1], int) and desc_shape[-1] != manifest.descriptor_dim:
        raise ManifestError(
            f"the model's descriptor has {desc_shape[-1]} values, "
            f"its manifest says descriptor_dim={manifest.descriptor_dim}"
        )
    for spec in [*manifest.inputs, *manifest.outputs]:
        node = actual_in.get(spec.name) or actual_out.get(spec.name)
        if node is None:
            raise ManifestError(f"manifest names {spec.name!r}, which the model does not have")
        dtype = _ORT_DTYPES.get(node.type, node.type)
        if dtype != spec.dtype:
            raise ManifestError(f"{spec.name}: model dtype {dtype}, manifest says {spec.dtype}")
        if len(node.shape) != len(spec.shape):
            raise ManifestError(f"{spec.name}: model rank {len(node.shape)} != manifest's")
        for got, want in zip(node.shape, spec.shape, strict=True):
            if isinstance(want, int) and isinstance(got, int) and got != want:
                raise ManifestError(f"{spec.name}: model shape {node.shape}, manifest {spec.shape}")


@dataclass(frozen=True)
class Candidate:
    """One engine + precision measured at start: model time (ms, batch 1) and the parity gate."""

    engine: str
    precision: str
    model_ms: float | None = None
    cosine_min: float | None = None
    same_top1: bool | None = None
    passed: bool = False
    note: str = ""
    cache: dict = field(default_factory=dict)  # compiled-model cache: folder, hit, compile_s
    rewrite: str = ""  # graph_rewrite tag of the graph it ran ("": the file as stored)


def parity(
    reference: NDArray[np.float32], candidate: NDArray[np.float32]
) -> tuple[float, bool, bool]:
    """(min cosine, same nearest other cloud, passed) of candidate descriptors (n, D) vs ORT's."""
    ref = reference / np.linalg.norm(reference, axis=1, keepdims=True)
    cand = candidate / np.linalg.norm(candidate, axis=1, keepdims=True)
    cosine = float(np.min(np.sum(ref * cand, axis=1)))
    same = True
    if len(ref) > 1:
        want, got = ref @ ref.T, cand @ ref.T
        np.fill_diagonal(want, -np.inf)
        np.fill_diagonal(got, -np.inf)
        same = bool((want.argmax(1) == got.argmax(1)).all())
    return cosine, same, cosine >= PARITY_COSINE and same


def openvino_precisions() -> list[str]:
    """Precisions OpenVINO's CPU plugin runs natively here ([] without openvino)."""
    try:
        import openvino as ov
    except ImportError:
        return []
    caps = ov.Core().get_property("CPU", "OPTIMIZATION_CAPABILITIES")
    return ["fp32"] + (["bf16"] if "BF16" in caps else [])


def _openvino_found() -> bool:
    """Whether openvino can be imported (found, not imported): without it no OpenVINO graph is
    rewritten for nothing (its candidates are refused with the reason)."""
    import importlib.util

    try:
        return importlib.util.find_spec("openvino") is not None
    except (ImportError, ValueError):
        return False


def _engines(name: str, value: bool | Sequence[str], default: tuple[str, ...]) -> tuple[str, ...]:
    """A rewrite's engines: True -> ``default`` (those it measured faster on), False -> none."""
    engines = (default if value else ()) if isinstance(value, bool) else tuple(value)
    if not set(engines) <= set(REWRITABLE):
        raise ValueError(f"{name} names engines of {' / '.join(REWRITABLE)}: {value}")
    return engines


class _OpenVinoRunner:
    """The model compiled by OpenVINO for the CPU; one infer request per calling thread.

    With ``cache_dir`` the compiled model is kept in its key's folder (``compiled_cache``) and
    imported at the next start; an entry OpenVINO cannot import is deleted and compiled again.
    """

    def __init__(
        self,
        model_path: Path,
        threads: int,
        precision: str,
        *,
        sha256: str = "",
        cache_dir: Path | None = None,
        model_bytes: bytes | None = None,
        rewrite: str = "",
        streams: int = 1,
    ) -> None:
        import openvino as ov

        # one stream per concurrent caller, each of ``threads`` threads: with one stream the
        # infer requests of two callers queue on it (8.1 vs ONNX Runtime's 13.1 queries/s at 8
        # clients on 2 workers, python -m bench.serving --engines)
        config = {
            "INFERENCE_NUM_THREADS": threads * streams,
            "NUM_STREAMS": streams,
            "PERFORMANCE_HINT": "LATENCY",
            "INFERENCE_PRECISION_HINT": _OV_PRECISION[precision],
        }
        core = ov.Core()
        t0 = time.perf_counter()
        # a rewritten graph exists only in memory; rewrite is then part of the cache key
        model = str(model_path) if model_bytes is None else core.read_model(io.BytesIO(model_bytes))
        self.cache: dict = {}
        if cache_dir is not None:
            # the key names the bytes compiled: the manifest's sha only once it was checked
            sha256 = sha256 or compiled_cache.file_sha256(model_path)
            key = compiled_cache.CacheKey(
                sha256,
                "openvino",
                ov.get_version(),
                precision,
                compiled_cache.cpu_identity(),
                rewrite if model_bytes is not None else "",
            )
            try:
                folder = compiled_cache.entry_folder(cache_dir, key)
                before = compiled_cache.snapshot(folder)
            except OSError as exc:  # a read-only or full disk must not stop the service
                log.warning("compiled-model cache %s not usable (%s); compiling", cache_dir, exc)
                cache_dir = None
        if cache_dir is None:
            self.compiled = core.compile_model(model, "CPU", config)
        else:
            try:
                self.compiled = core.compile_model(
                    model, "CPU", {**config, "CACHE_DIR": str(folder)}
                )
            except RuntimeError as exc:  # an entry OpenVINO cannot import: compile afresh
                log.warning("compiled-model cache %s unusable (%s); compiling again", folder, exc)
                compiled_cache.clear(folder)
                compiled_cache.entry_folder(cache_dir, key)
                before = {}
                self.compiled = core.compile_model(
                    model, "CPU", {**config, "CACHE_DIR": str(folder)}
                )
            after = compiled_cache.snapshot(folder)
            self.cache = {"folder": str(folder), "hit": bool(before) and after == before}
        self.cache["compile_s"] = round(time.perf_counter() - t0, 3)
        self.outputs = [self.compiled.output(name) for name in OUTPUT_NAMES]
        self._local = threading.local()

    def run(self, names: list[str], feeds: dict[str, NDArray]) -> list[NDArray]:
        request = getattr(self._local, "request", None)
        if request is None:
            request = self._local.request = self.compiled.create_infer_request()
        result = request.infer(feeds)
        return [np.asarray(result[o]) for o in self.outputs]


def gate_clouds(num_points: int) -> NDArray[np.float32]:
    """The shipped example clouds (prepared submaps) of the right size, else the warm-up cloud."""
    from service.pointcloud.formats import read_path

    clouds = []
    for path in sorted(_EXAMPLES.glob("*.bin")):
        xyz = read_path(path, "pnv-bin").xyz
        if xyz.shape == (num_points, 3):
            clouds.append(xyz)
    if len(clouds) < 2:
        rng = np.random.default_rng(1)
        clouds = [_warmup_cloud(num_points)] + [
            rng.uniform(-0.5, 0.5, size=(num_points, 3)).astype(np.float32) for _ in range(3)
        ]
    return np.stack(clouds[:8]).astype(np.float32)


def _wanted(engine: str, precision: str) -> list[tuple[str, str]]:
    """The (engine, precision) candidates a setting asks to measure; ORT fp32 is among them
    wherever ONNX Runtime may serve (a requested int8 is compared with it too)."""
    wanted: list[tuple[str, str]] = []
    if engine in ("auto", "onnxruntime") and precision in ("auto", "fp32", "int8"):
        wanted.append(("onnxruntime", "fp32"))
    if (engine, precision) in (("auto", "auto"), ("auto", "int8"), ("onnxruntime", "int8")):
        wanted.append(("onnxruntime", "int8"))
    if engine in ("auto", "openvino"):
        for p in ("fp32", "bf16") if precision == "auto" else (precision,):
            wanted.append(("openvino", p))
    return wanted


class Engine:
    """One ONNX Runtime session plus the grouping its inputs need."""

    def __init__(
        self,
        model_path: str | Path,
        *,
        threads: int = 2,
        max_batch: int = 8,
        warmup: bool = True,
        check_sha: bool = True,
        engine: str = "onnxruntime",
        precision: str = "auto",
        cache_dir: str | Path | None = None,
        fold_bn: bool | Sequence[str] = False,
        long_max: bool | Sequence[str] = False,
        tile_max: bool | Sequence[str] = False,
        streams: int = 1,
    ) -> None:
        # ORT 1.2x+ writes a telemetry database under ~/.cache unless told not to before import.
        os.environ.setdefault("ORT_DISABLE_TELEMETRY", "1")
        import onnxruntime as ort

        ort.disable_telemetry_events()
        if engine not in ENGINES or precision not in PRECISIONS:
            raise ValueError(f"engine must be one of {ENGINES}, precision one of {PRECISIONS}")
        if engine == "onnxruntime" and precision not in ("auto", "fp32", "int8"):
            raise ManifestError(
                f"onnxruntime runs the model as stored (fp32) or int8-quantised, not {precision}"
            )
        self._load_manifest(model_path, check_sha)
        self.max_batch = max_batch
        self.threads = threads
        if int(streams) < 1:
            raise ValueError(f"streams must be >= 1, got {streams}")
        self.streams = int(streams)  # concurrent callers (OpenVINO compiles a stream for each)
        self.cache_dir = None if cache_dir is None else Path(cache_dir)
        self.fold_engines = _engines("fold_bn", fold_bn, FOLD_BN_ENGINES)
        self.long_max_engines = _engines("long_max", long_max, LONG_MAX_ENGINES)
        self.tile_max_engines = _engines("tile_max", tile_max, TILE_MAX_ENGINES)
        self.fold_bn, self.long_max = bool(self.fold_engines), bool(self.long_max_engines)
        self.tile_max = bool(self.tile_max_engines)
        self.requested_engine, self.requested_precision = engine, precision  # the settings
        key, record = self._recorded_choice(engine, precision)
        # a cached choice pays nothing for the other engine's rewritten graph (ONNX Runtime's
        # session then runs the file as stored: it is never served, and it is the reference)
        chosen = None if record is None else record["chosen"]
        self._build_graphs(
            openvino=engine in ("auto", "openvino")
            and (chosen is None or chosen["engine"] == "openvino")
            and _openvino_found(),
            onnxruntime=chosen is None
            or (chosen["engine"], chosen["precision"]) == ("onnxruntime", "fp32"),
        )
        # None: ONNX Runtime on self.session; else OpenVINO, or the ORT int8 session
        self._runner: _OpenVinoRunner | None = None
        self.engine_name, self.precision = "onnxruntime", "fp32"
        self.candidates: list[Candidate] = []
        self.int8_report: dict = {}  # the quantised graph's build / cache, where one was made
        # where the choice came from: measured at this start, or read from its record
        self.choice: dict = {"cached": False}
        # a bit-identical rewrite (graph_rewrite.EXACT_TAGS) alone needs no gate, as ONNX
        # Runtime's own graph optimisations have none: it is checked bit for bit in the tests
        if engine != "onnxruntime" or precision not in ("auto", "fp32") or self._ort_gated():
            stale = "" if record is None else self._reuse_choice(record, engine, precision)
            if record is None or stale:
                self._measure_choice(engine, precision, key, stale)
        self._graphs = {}
        if warmup:
            self._warm_up()
        log.info(
            "model %s (%s) loaded: sha %s, %d threads, engine %s %s, rewrite %s",
            self.model_path.name,
            self.manifest.variant,
            self.sha[:12],
            threads,
            self.engine_name,
            self.precision,
            self.rewrite or "none",
        )

    def _load_manifest(self, model_path: str | Path, check_sha: bool) -> None:
        """The model file's manifest (its sha checked when ``check_sha``) and the sizes from it."""
        self.model_path = Path(model_path)
        if not self.model_path.is_file():
            raise ManifestError(f"model file not found: {self.model_path}")
        self.manifest = load_manifest(self.model_path, check_sha=check_sha)
        self.sha = self.manifest.sha256
        self.descriptor_dim = self.manifest.descriptor_dim
        self.num_points = self.manifest.num_points
        self.grouping = grouping_params_from(self.manifest)
        self._sha_checked = check_sha

    def _build_graphs(self, openvino: bool, onnxruntime: bool = True) -> None:
        """The rewritten graphs this start may serve, and the ONNX Runtime session on its own."""
        self.rewrite_report: dict = {}
        # the rewritten graph of each engine, while sessions are built; only for an engine this
        # start may serve, so an ORT-only start pays nothing for OpenVINO's fold
        self._graphs: dict[str, bytes] = {}
        self._parsed: dict[str, object] = {}  # the parsed file and its fold, shared by both
        self._ort_rewrite = self._rewrite("onnxruntime") if onnxruntime else ""
        self._ort_built, self._ov_built = onnxruntime, openvino
        self._ov_rewrite = self._rewrite("openvino") if openvino else ""
        self._parsed = {}
        self.rewrite = self._ort_rewrite  # of the graph being served ("": the file as stored)
        self.session = self._ort_session(self._graphs.get("onnxruntime"))
        _check_session_against_manifest(self.session, self.manifest)

    def _warm_up(self) -> None:
        """One run on a fixed cloud: a manifest that lies about the sizes would pass start-up and
        fail every request."""
        out = self.embed(
            np.zeros((1, self.num_points, 3), np.float32) + _warmup_cloud(self.num_points)
        )
        if out.descriptors.shape != (1, self.descriptor_dim):
            raise ManifestError(
                f"the model gives descriptors of shape {out.descriptors.shape[1:]}, "
                f"its manifest says descriptor_dim={self.descriptor_dim}"
            )
        if out.attention.shape != (1, self.num_points):
            raise ManifestError(
                f"the model gives attention of shape {out.attention.shape[1:]}, "
                f"its manifest says num_points={self.num_points}"
            )

    def _ort_session(self, model_bytes: bytes | None = None):
        """An ONNX Runtime session of the file, or of ``model_bytes`` (a rewritten graph)."""
        import onnxruntime as ort

        opts = ort.SessionOptions()
        opts.intra_op_num_threads = self.threads
        opts.inter_op_num_threads = 1
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        source = str(self.model_path) if model_bytes is None else model_bytes
        return ort.InferenceSession(source, sess_options=opts, providers=["CPUExecutionProvider"])

    def _rewrite(self, engine: str) -> str:
        """Build ``engine``'s graph with the rewrites configured for it (``self._graphs``); its
        rewrite tag ("" where nothing was rewritten: the engine runs the file as stored).
        OpenVINO's is kept in the compiled-model cache: its fold and tiling (about a second of
        every start that builds it) are made once per model, read back after."""
        fold, long_max = engine in self.fold_engines, engine in self.long_max_engines
        tile = engine in self.tile_max_engines
        if not (fold or long_max or tile):
            return ""
        if engine != "openvino" or self.cache_dir is None:
            return self._rewrite_now(engine)
        sha = self.sha if self._sha_checked else compiled_cache.file_sha256(self.model_path)

        def make() -> tuple[bytes, str]:
            tag = self._rewrite_now(engine)
            return (self._graphs.get(engine, b"") if tag else b""), tag

        data, tag = self._cached_graph(
            f"{engine}:fold={fold},tile={tile},long_max={long_max}",
            sha,
            "fp32",
            make,
            engine,
            self.rewrite_report,
        )
        if data:
            self._graphs[engine] = data
        return tag

    def _cached_graph(
        self, what: str, source_sha: str, precision: str, make, name: str, report: dict
    ) -> tuple[bytes, str]:
        """A rewritten graph -> (bytes, rewrite tag) from its compiled-model cache folder, else
        ``make()`` (kept there for the next start). The key: ``what`` (the rewrites asked), the
        sha of the graph they rewrite, the onnx version and the rewriting code itself, so that a
        warm start need not import onnx (about a second) to learn the rewrites' version tags.
        ``report`` gets what ``make`` reported into it, and ``<name>_s`` / ``<name>_cached``."""
        from importlib import metadata

        try:
            onnx_version = metadata.version("onnx")
        except metadata.PackageNotFoundError:
            onnx_version = ""
        code = compiled_cache.file_sha256(Path(__file__).with_name("graph_rewrite.py"))[:16]
        key = compiled_cache.CacheKey(
            source_sha,
            "graph",
            onnx_version,
            precision,
            compiled_cache.cpu_identity(),
            f"{what},code={code}",
        )
        t0 = time.perf_counter()
        try:
            folder = compiled_cache.entry_folder(self.cache_dir, key)
        except OSError as exc:
            log.warning("compiled-model cache %s not usable (%s)", self.cache_dir, exc)
            return make()
        got = compiled_cache.read_graph(folder)
        if got is not None:
            data, tag, made = got
            report.update(made)
            report[f"{name}_s"] = round(time.perf_counter() - t0, 3)
            report[f"{name}_cached"] = True
            return data, tag
        before = dict(report)
        data, tag = make()
        made = {k: v for k, v in report.items() if before.get(k) != v and k != f"{name}_s"}
        compiled_cache.write_graph(folder, data, tag, made)
        return data, tag

    def _rewrite_now(self, engine: str) -> str:
        """``_rewrite``'s graph, made from the file now."""
        fold, long_max = engine in self.fold_engines, engine in self.long_max_engines
        tile = engine in self.tile_max_engines
        try:
            import onnx
        except ImportError:  # a runtime-only install (no train extra): serve the file as stored
            log.warning("graph rewrites: the onnx package is not installed; the file runs as is")
            return ""
        from service.model import graph_rewrite as gr

        t0 = time.perf_counter()
        if "file" not in self._parsed:
            self._parsed["file"] = onnx.load(str(self.model_path))
        model, tags = self._parsed["file"], []
        if fold:
            if "folded" not in self._parsed:
                folded, report = gr.fold_batchnorm(model)
                self._parsed["folded"] = folded if report.folded else None
                self.rewrite_report.update(
                    bn_before=report.bn_before,
                    bn_after=report.bn_after,
                    folded=len(report.folded),
                    skipped=report.skipped,
                )
            if self._parsed["folded"] is not None:
                model = self._parsed["folded"]
                tags.append(gr.FOLD_BN_TAG)
        if tile:  # before long_max: it tiles the layer's max, long_max then splits each tile's
            model, tiled = gr.tile_point_max(model)
            self.rewrite_report["tiled_max_pools"] = len(tiled.rewritten)
            if tiled.rewritten:
                tags.append(gr.TILE_MAX_TAG)
        if long_max:
            model, report = gr.split_long_max(model)
            self.rewrite_report["long_max_pools"] = len(report.rewritten)
            if report.rewritten:
                tags.append(gr.LONG_MAX_TAG)
        self.rewrite_report[f"{engine}_s"] = round(time.perf_counter() - t0, 3)
        if not tags:
            return ""
        self._graphs[engine] = model.SerializeToString()
        return "+".join(tags)

    def run(self, feeds: dict[str, NDArray]) -> list[NDArray]:
        """The model on one batch's grouped inputs (``group_batch``) -> [descriptors (B, D),
        attention (B, N)], on the engine chosen at start."""
        if self._runner is None:
            return self.session.run(list(OUTPUT_NAMES), feeds)
        return self._runner.run(list(OUTPUT_NAMES), feeds)

    def _choose(self, engine: str, precision: str) -> None:
        """Measure the candidates engine / precision allow, keep the fastest passing the gate."""
        clouds = gate_clouds(self.num_points)
        feeds = [group_batch(c[None], self.grouping) for c in clouds]
        # the reference is always ORT on the file as stored, whatever graph the others run
        plain = self._ort_session() if self._ort_rewrite else self.session
        reference = np.concatenate([plain.run(["descriptor"], f)[0] for f in feeds])
        self._reference = (_digest(clouds), reference)  # kept in the choice's record
        sessions = {"": plain, self._ort_rewrite: self.session}  # ORT by rewrite tag
        runners = self._gate(_wanted(engine, precision), feeds, reference)
        self._time_passing(feeds, runners, sessions)
        considered = self.candidates  # ORT fp32 is only timed beside a requested int8
        if precision != "auto":
            considered = [c for c in considered if c.precision == precision]
        passing = [c for c in considered if c.passed]
        if not passing:
            raise ManifestError(
                f"no engine passes the parity gate for engine={engine} precision={precision}: "
                + "; ".join(
                    f"{c.engine} {c.precision}: "
                    + (c.note or f"cosine {c.cosine_min:.5f}, same top-1 {c.same_top1}")
                    for c in considered
                )
            )
        best = min(passing, key=lambda c: c.model_ms)
        self.engine_name, self.precision = best.engine, best.precision
        self._runner = runners[(best.engine, best.precision)]
        self.rewrite = best.rewrite
        if self._runner is None:
            self.session = sessions[best.rewrite]
        elif self._ort_rewrite_failed(self.candidates):
            self.session = plain  # engine.session is never a graph that failed the gate
        log.info(
            "engine %s %s chosen of %s",
            best.engine,
            best.precision,
            [
                (c.engine, c.precision, c.model_ms, c.cosine_min, c.passed, c.note)
                for c in self.candidates
            ],
        )

    def _ort_gated(self) -> bool:
        """Whether ONNX Runtime's graph carries a rewrite that is not bit-identical (gated)."""
        return bool(set(self._ort_rewrite.split("+")) - EXACT_TAGS - {""})

    def _ort_rewrite_failed(self, candidates: Sequence[Candidate]) -> bool:
        """Whether ONNX Runtime's rewritten fp32 graph failed the gate among ``candidates``."""
        return any(
            c.rewrite and not c.passed
            for c in candidates
            if (c.engine, c.precision) == ("onnxruntime", "fp32")
        )

    def _recorded_choice(self, engine: str, precision: str) -> tuple[dict | None, dict | None]:
        """(the choice's key, the record an earlier start wrote for it): (None, None) without a
        cache or where these settings leave nothing to choose; the record None where there is
        none (or it is unreadable: measured now)."""
        may_choose = engine != "onnxruntime" or precision not in ("auto", "fp32")
        may_choose = may_choose or "onnxruntime" in (*self.fold_engines, *self.tile_max_engines)
        if not may_choose or self.cache_dir is None:
            return None, None
        key = self.choice_key(engine, precision)
        return key, compiled_cache.read_choice(self.cache_dir, key)

    def choice_key(self, engine: str, precision: str) -> dict:
        """What the engine choice depends on, the key of its record (``compiled_cache``): the
        model's bytes, the CPU, the runtimes' versions, the int8 recipe and the settings."""
        from importlib import metadata

        import onnxruntime as ort

        from service.model import quantise

        def version(dist: str) -> str:
            try:
                return metadata.version(dist)
            except metadata.PackageNotFoundError:
                return ""

        sha = self.sha if self._sha_checked else compiled_cache.file_sha256(self.model_path)
        return {
            "format": compiled_cache.CHOICE_FORMAT,
            "model_sha256": sha,
            "cpu": compiled_cache.cpu_identity(),
            "onnxruntime": ort.__version__,
            "openvino": version("openvino"),
            "onnx": version("onnx"),  # the rewrites and int8 need it
            "int8_recipe": quantise.recipe_for_cpu().tag(),
            "engine": engine,
            "precision": precision,
            "threads": self.threads,
            "streams": self.streams,
            "fold_bn": sorted(self.fold_engines),
            "long_max": sorted(self.long_max_engines),
            "tile_max": sorted(self.tile_max_engines),
        }

    def _measure_choice(self, engine: str, precision: str, key: dict | None, stale: str) -> None:
        """``_choose`` (every candidate gated and timed), its record written where ``key``."""
        if not self._ort_built:  # skipped for a cached choice of another engine
            self._ort_rewrite = self.rewrite = self._rewrite("onnxruntime")
            self.session = self._ort_session(self._graphs.get("onnxruntime"))
            self._ort_built = True
        if engine in ("auto", "openvino") and not self._ov_built and _openvino_found():  # likewise
            self._ov_rewrite = self._rewrite("openvino")
            self._ov_built = True
        self._parsed = {}
        t0 = time.perf_counter()
        self._choose(engine, precision)
        measured_at = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        self.choice = {"cached": False, "measured_at": measured_at}
        self.choice["measure_s"] = round(time.perf_counter() - t0, 3)
        if stale:
            self.choice["stale"] = stale  # why the record was not used
        if key is None:  # no compiled-model cache: measured at every start
            self.choice["record"] = None
            return
        record = {
            "chosen": {
                "engine": self.engine_name,
                "precision": self.precision,
                "rewrite": self.rewrite,
            },
            "candidates": [dataclasses.asdict(c) for c in self.candidates],
            "measured_at": measured_at,
            "measure_s": self.choice["measure_s"],
            # ORT's descriptors of the gate clouds: a warm start gates the chosen one against
            # them (the key holds what they depend on: model bytes, ORT version, CPU, threads)
            "reference": {
                "clouds_sha256": self._reference[0],
                "sha256": _digest(self._reference[1]),
                "descriptors": self._reference[1].tolist(),
            },
        }
        path = compiled_cache.write_choice(self.cache_dir, key, record)
        self.choice["record"] = None if path is None else str(path)

    def _reuse_choice(self, record: dict, engine: str, precision: str) -> str:
        """Serve the engine ``record`` chose, after the parity gate on it alone (no timing):
        "" where it is served, else why not (the caller measures every candidate again)."""
        chosen = record["chosen"]
        eng, prec, rewrite = chosen["engine"], chosen["precision"], chosen["rewrite"]
        wanted = [w for w in _wanted(engine, precision) if precision == "auto" or w[1] == precision]
        if (eng, prec) not in wanted:
            return (
                f"the record chose {eng} {prec}, not one of engine={engine} precision={precision}"
            )
        try:
            candidates = [Candidate(**c) for c in record["candidates"]]
        except TypeError as exc:
            return f"the record's candidates are unreadable ({exc})"
        t0 = time.perf_counter()
        ort_exact = not self._ort_gated()
        runner, check = None, None
        plain = None  # ONNX Runtime on the file as stored, where this start builds one
        if (eng, prec) == ("onnxruntime", "fp32") and rewrite == "":
            plain = self._ort_session() if self._ort_rewrite else self.session
            check = Candidate(eng, prec, None, 1.0, True, True)  # the reference itself
        elif (eng, prec, rewrite) == ("onnxruntime", "fp32", self._ort_rewrite) and ort_exact:
            check = Candidate(eng, prec, None, 1.0, True, True, rewrite=rewrite)  # bit-identical
        else:
            clouds = gate_clouds(self.num_points)
            feeds = [group_batch(c[None], self.grouping) for c in clouds]
            reference = _stored_reference(record, clouds, self.descriptor_dim)
            if reference is None:  # an older or damaged record: ORT's own, as at a cold start
                plain = self.session if ort_exact else self._ort_session()
                reference = np.concatenate([plain.run(["descriptor"], f)[0] for f in feeds])
            before = len(self.candidates)
            runners = self._gate([(eng, prec)], feeds, reference)
            check, self.candidates = self.candidates[before], self.candidates[:before]
            runner = runners.get((eng, prec))
            if not check.passed:
                why = check.note or f"cosine {check.cosine_min:.5f}, same top-1 {check.same_top1}"
                log.warning("cached engine choice %s %s fails the gate now (%s)", eng, prec, why)
                self.int8_report = {}
                return f"{eng} {prec} fails the gate now: {why}"
            if check.rewrite != rewrite:
                self.int8_report = {}
                return f"{eng} {prec} now runs graph {check.rewrite!r}, the record's {rewrite!r}"
        self.engine_name, self.precision, self.rewrite = eng, prec, rewrite
        self._runner = runner
        if runner is None and rewrite != self._ort_rewrite:
            self.session = plain
        elif runner is not None and self._ort_rewrite and self._ort_rewrite_failed(candidates):
            self.session = self._ort_session()
        # the candidates as measured then; the chosen one with this start's gate and cache
        self.candidates = [
            dataclasses.replace(
                c,
                cosine_min=check.cosine_min,
                same_top1=check.same_top1,
                passed=check.passed,
                cache=check.cache,
            )
            if (c.engine, c.precision, c.rewrite) == (eng, prec, rewrite) and c.passed
            else c
            for c in candidates
        ]
        path = compiled_cache.choice_path(self.cache_dir, record["key"])
        self.choice = {
            "cached": True,
            "measured_at": record.get("measured_at"),
            "measure_s": record.get("measure_s"),
            "record": str(path),
            "check_s": round(time.perf_counter() - t0, 3),
        }
        log.info("engine %s %s from the cached choice %s (gated again)", eng, prec, path)
        return ""

    def _gate(
        self, wanted: list[tuple[str, str]], feeds: list[dict], reference: NDArray
    ) -> dict[tuple[str, str], _OpenVinoRunner | None]:
        """Each wanted (engine, precision) built and sent through the parity gate against
        ``reference`` (``self.candidates``, refusals with the reason); the runners built (None:
        ONNX Runtime on ``self.session``)."""
        # openvino is imported only where one of its candidates is wanted (a cached int8 choice)
        ov_precisions = openvino_precisions() if any(e == "openvino" for e, _ in wanted) else []
        runners: dict[tuple[str, str], _OpenVinoRunner | None] = {}
        for eng, prec in wanted:
            if (eng, prec) == ("onnxruntime", "int8"):
                self._int8_candidate(feeds, reference, runners)
                continue
            if eng == "openvino" and prec not in ov_precisions:
                why = "openvino is not installed" if not ov_precisions else f"no {prec} on this CPU"
                if prec == "int8":
                    why = INT8_REFUSAL
                self.candidates.append(Candidate(eng, prec, note=why))
                continue
            runner = None
            if eng == "openvino":
                runner = _OpenVinoRunner(
                    self.model_path,
                    self.threads,
                    prec,
                    sha256=self.sha if self._sha_checked else "",
                    cache_dir=self.cache_dir,
                    model_bytes=self._graphs.get("openvino"),
                    rewrite=self._ov_rewrite,
                    streams=self.streams,
                )
            run = self.session.run if runner is None else runner.run
            descs = np.concatenate([run(list(OUTPUT_NAMES), f)[0] for f in feeds])
            cosine, same, ok = parity(reference, descs)
            cache = {} if runner is None else dict(runner.cache)
            rewrite = self._ort_rewrite if runner is None else self._ov_rewrite
            self.candidates.append(
                Candidate(eng, prec, None, cosine, same, ok, cache=cache, rewrite=rewrite)
            )
            runners[(eng, prec)] = runner
            if eng == "onnxruntime" and self._ort_rewrite and not ok:
                # ORT on the file as stored is the reference: it passes by definition
                log.warning("the rewritten graph fails the gate on ONNX Runtime (%.6f)", cosine)
                self.candidates.append(Candidate(eng, prec, None, 1.0, True, True))
        return runners

    def _time_passing(self, feeds: list[dict], runners: dict, sessions: dict) -> None:
        """Each passing candidate's median batch-1 time (``model_ms``), timed in turns so that a
        change of machine load during the measurement falls on all of them alike."""
        timed = [i for i, c in enumerate(self.candidates) if c.passed]
        times: dict[int, list[float]] = {i: [] for i in timed}
        for f in feeds * 2 if len(timed) > 1 else feeds:  # one candidate: nothing to compare
            for i in timed:
                c = self.candidates[i]
                runner = runners[(c.engine, c.precision)]
                run = sessions[c.rewrite].run if runner is None else runner.run
                t0 = time.perf_counter()
                run(list(OUTPUT_NAMES), f)
                times[i].append((time.perf_counter() - t0) * 1e3)
        for i in timed:
            self.candidates[i] = dataclasses.replace(
                self.candidates[i], model_ms=float(np.median(times[i]))
            )

    def _int8_candidate(self, feeds: list[dict], reference: NDArray, runners: dict) -> None:
        """ONNX Runtime on the calibrated static-int8 graph (``quantise``), gated like the rest;
        where it is not offered, a refused candidate with the reason."""
        from service.model import quantise

        why = quantise.int8_refusal(self.num_points)
        if why:
            self.candidates.append(Candidate("onnxruntime", "int8", note=why))
            return
        recipe = quantise.recipe_for_cpu()
        try:
            data, self.int8_report = quantise.load_or_build(
                self.model_path,
                self.sha if self._sha_checked else "",
                self.grouping,
                recipe,
                self.cache_dir,
            )
            tag = recipe.tag()
            if "onnxruntime" in self.long_max_engines:  # bit-identical; the QDQ keeps ReduceMax
                data, tag = self._int8_long_max(data, tag)
            session = self._ort_session(data)
        except Exception as exc:  # a graph the quantiser cannot take costs int8, not the start
            log.warning("int8 quantisation failed: %s", exc, exc_info=True)
            note = f"int8 quantisation failed: {type(exc).__name__}: {exc}"
            self.candidates.append(Candidate("onnxruntime", "int8", note=note[:500]))
            return
        descs = np.concatenate([session.run(["descriptor"], f)[0] for f in feeds])
        cosine, same, ok = parity(reference, descs)
        cache = {
            k: self.int8_report[k] for k in ("folder", "hit", "build_s") if k in self.int8_report
        }
        self.candidates.append(
            Candidate("onnxruntime", "int8", None, cosine, same, ok, cache=cache, rewrite=tag)
        )
        # InferenceSession.run has the runner's signature: it is served like one
        runners[("onnxruntime", "int8")] = session

    def _int8_long_max(self, data: bytes, tag: str) -> tuple[bytes, str]:
        """The int8 graph with ONNX Runtime's long max-pools split (as its fp32 graph), applied
        after the cache (the cached blob stays the quantiser's) -> (graph bytes, rewrite tag);
        kept in the compiled-model cache (keyed by the quantised graph's sha) where there is
        one."""
        if self.cache_dir is None:
            return self._int8_long_max_now(data, tag)
        import hashlib

        split, suffix = self._cached_graph(
            "onnxruntime-int8:long_max",
            hashlib.sha256(data).hexdigest(),
            "int8",
            lambda: self._int8_split(data),
            "long_max",
            self.int8_report,
        )
        return (split, f"{tag}+{suffix}") if suffix else (data, tag)

    def _int8_split(self, data: bytes) -> tuple[bytes, str]:
        """(the split graph, the long_max tag), or (b"", "") where nothing was split."""
        split, tag = self._int8_long_max_now(data, "")
        return (split, tag.lstrip("+")) if tag else (b"", "")

    def _int8_long_max_now(self, data: bytes, tag: str) -> tuple[bytes, str]:
        """``_int8_long_max``, made now."""
        import onnx

        from service.model import graph_rewrite as gr

        t0 = time.perf_counter()
        model, report = gr.split_long_max(onnx.load_from_string(data))
        self.int8_report["long_max_pools"] = len(report.rewritten)
        self.int8_report["long_max_s"] = round(time.perf_counter() - t0, 3)
        if not report.rewritten:
            return data, tag
        return model.SerializeToString(), f"{tag}+{gr.LONG_MAX_TAG}"

    def engine_info(self) -> dict:
        """The engine in use and what was measured at start (for /v1/info)."""
        return {
            "engine": self.engine_name,
            "precision": self.precision,
            "requested": {"engine": self.requested_engine, "precision": self.requested_precision},
            "threads": self.threads,
            "streams": self.streams,
            "candidates": [dataclasses.asdict(c) for c in self.candidates],
            # measured at this start (cached false) or read from the record of an earlier one
            # (cached true: its candidates, the chosen one gated again, nothing timed)
            "choice": dict(self.choice),
            "rewrite": {
                "fold_bn": list(self.fold_engines),
                "long_max": list(self.long_max_engines),
                "tile_max": list(self.tile_max_engines),
                "applied": self.rewrite,
                **self.rewrite_report,
            },
            # the quantised graph (nodes, FLOPs share, calibration, cache) where one was made
            "int8": self.int8_report,
        }

    def batches(self, points: NDArray[np.float32]) -> Iterator[NDArray[np.float32]]:
        """Prepared submaps (B, N, 3), checked and made float32, ``max_batch`` at a time."""
        points = np.ascontiguousarray(points, dtype=np.float32)
        if points.ndim != 3 or points.shape[1:] != (self.num_points, 3):
            raise InvalidInput(f"expected (B, {self.num_points}, 3) points, got {points.shape}")
        for start in range(0, points.shape[0], self.max_batch):
            yield points[start : start + self.max_batch]

    def embed(self, points: NDArray[np.float32]) -> EmbedResult:
        """Prepared submaps (B, N, 3) float32 -> descriptors (B, D) and attention (B, N), with
        the two steps' times, for offline callers (benchmarks, evaluation, training reports). The
        service's data path runs the steps itself, with cancel checks between them
        (``Pipeline.embed_prepared``)."""
        descs, atts = [], []
        t = {"grouping": 0.0, "model": 0.0}
        for batch in self.batches(points):
            t0 = time.perf_counter()
            feeds = group_batch(batch, self.grouping)
            t1 = time.perf_counter()
            desc, att = self.run(feeds)
            t["grouping"] += (t1 - t0) * 1e3
            t["model"] += (time.perf_counter() - t1) * 1e3
            descs.append(desc)
            atts.append(att)
        return EmbedResult(
            descriptors=np.concatenate(descs).astype(np.float32, copy=False),
            attention=np.concatenate(atts).astype(np.float32, copy=False),
            timings_ms=t,
        )


def _digest(array: NDArray) -> str:
    """sha256 of an array's float32 bytes (hex)."""
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(array, dtype=np.float32).tobytes()).hexdigest()


def _stored_reference(record: dict, clouds: NDArray, dim: int) -> NDArray[np.float32] | None:
    """ORT's descriptors of ``clouds`` kept in a choice record, where they are whole and of
    these very clouds (else None)."""
    stored = record.get("reference")
    try:
        reference = np.asarray(stored["descriptors"], dtype=np.float32)
        whole = stored["clouds_sha256"] == _digest(clouds) and stored["sha256"] == _digest(
            reference
        )
    except (TypeError, KeyError, ValueError):
        return None
    return reference if whole and reference.shape == (len(clouds), dim) else None


def _warmup_cloud(n: int) -> NDArray[np.float32]:
    """A fixed non-degenerate cloud for the warm-up run."""
    rng = np.random.default_rng(0)
    return rng.uniform(-0.5, 0.5, size=(n, 3)).astype(np.float32)
