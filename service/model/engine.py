"""ONNX Runtime engine: prepared submaps -> (descriptors, attention), with the NumPy grouping.

The session is created once (after any fork), with explicit intra-op threads since ORT does not
see container CPU limits. ``InferenceSession.run`` is thread-safe, so one engine serves all
request threads.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from service.errors import InvalidInput, ManifestError
from service.model.manifest import Manifest, load_manifest
from service.pointcloud.grouping import CONTRACT_INPUTS, GroupingParams, group_batch

log = logging.getLogger(__name__)

_ORT_DTYPES = {"tensor(float)": "float32", "tensor(int64)": "int64", "tensor(float16)": "float16"}
OUTPUT_NAMES = ("descriptor", "attention")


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
    ) -> None:
        # ORT 1.2x+ writes a telemetry database under ~/.cache unless told not to before import.
        os.environ.setdefault("ORT_DISABLE_TELEMETRY", "1")
        import onnxruntime as ort

        ort.disable_telemetry_events()
        self.model_path = Path(model_path)
        if not self.model_path.is_file():
            raise ManifestError(f"model file not found: {self.model_path}")
        self.manifest = load_manifest(self.model_path, check_sha=check_sha)
        self.sha = self.manifest.sha256
        self.descriptor_dim = self.manifest.descriptor_dim
        self.num_points = self.manifest.num_points
        self.grouping = grouping_params_from(self.manifest)
        self.max_batch = max_batch
        self.threads = threads

        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        self.session = ort.InferenceSession(
            str(self.model_path), sess_options=opts, providers=["CPUExecutionProvider"]
        )
        _check_session_against_manifest(self.session, self.manifest)
        if warmup:
            out = self.embed(
                np.zeros((1, self.num_points, 3), np.float32) + _warmup_cloud(self.num_points)
            )
            # A manifest that lies about the sizes would pass start-up and fail every request.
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
        log.info(
            "model %s (%s) loaded: sha %s, %d threads",
            self.model_path.name,
            self.manifest.variant,
            self.sha[:12],
            threads,
        )

    def embed(
        self, points: NDArray[np.float32], *, check: Callable[[str], None] | None = None
    ) -> EmbedResult:
        """Prepared submaps (B, N, 3) float32 -> descriptors (B, D) and attention (B, N).

        ``check(stage)`` runs before each chunk's "grouping" and "model" halves (a cancel token
        raises there, so abandoned work stops at a stage boundary)."""
        points = np.ascontiguousarray(points, dtype=np.float32)
        if points.ndim != 3 or points.shape[1:] != (self.num_points, 3):
            raise InvalidInput(f"expected (B, {self.num_points}, 3) points, got {points.shape}")
        descs, atts = [], []
        t_group = t_model = 0.0
        for start in range(0, points.shape[0], self.max_batch):
            chunk = points[start : start + self.max_batch]
            if check is not None:
                check("grouping")
            t0 = time.perf_counter()
            feeds = group_batch(chunk, self.grouping)
            t1 = time.perf_counter()
            if check is not None:
                check("model")
            desc, att = self.session.run(list(OUTPUT_NAMES), feeds)
            t2 = time.perf_counter()
            t_group += t1 - t0
            t_model += t2 - t1
            descs.append(desc)
            atts.append(att)
        return EmbedResult(
            descriptors=np.concatenate(descs).astype(np.float32, copy=False),
            attention=np.concatenate(atts).astype(np.float32, copy=False),
            timings_ms={"grouping": t_group * 1e3, "model": t_model * 1e3},
        )


def _warmup_cloud(n: int) -> NDArray[np.float32]:
    """A fixed non-degenerate cloud for the warm-up run."""
    rng = np.random.default_rng(0)
    return rng.uniform(-0.5, 0.5, size=(n, 3)).astype(np.float32)
