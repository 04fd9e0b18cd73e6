"""torch / ONNX Runtime parity: thresholds, the comparison, timing."""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from model_export.export.clouds import synthetic_clouds
from model_export.export.common import (
    OUTPUT_NAMES,
)
from service.pointcloud.grouping import contract_names

if TYPE_CHECKING:
    from model_export.network import NetworkConfig, PlaceRecognitionNet

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ParityThresholds:
    """Acceptance limits of the torch/ORT comparison (None: not checked)."""

    descriptor_max_abs: float | None = 1e-4
    descriptor_min_cosine: float = 0.9999
    attention_max_abs: float | None = 1e-4


# fp32 must match torch to rounding; the smaller storages change the weights themselves, so
# they are judged by descriptor cosine (and a loose attention bound for the fp16 backbone).
THRESHOLDS: dict[str, ParityThresholds] = {
    "fp32": ParityThresholds(),
    "fp16": ParityThresholds(None, 0.9999, 5e-2),
    "int8-fc": ParityThresholds(None, 0.999, 5e-2),
}


class ParityError(RuntimeError):
    """The exported graph does not reproduce the torch model; nothing was written."""

    def __init__(self, message: str, figures: dict[str, Any]) -> None:
        super().__init__(message)
        self.figures = figures


def ort_session(path: Path | str, threads: int = 2) -> Any:
    """A CPU ONNX Runtime session with explicit threads."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(str(path), sess_options=opts, providers=["CPUExecutionProvider"])


def _run_both(
    model: PlaceRecognitionNet, session: Any, clouds: NDArray[np.float32], batch: int
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """torch and ORT (descriptor, attention) over clouds in chunks of ``batch``."""
    import torch

    from model_export.network_embed import grouped_inputs

    names = contract_names(model.config.grouping_params())
    td, ta, od, oa = [], [], [], []
    for i in range(0, len(clouds), batch):
        inputs = grouped_inputs(clouds[i : i + batch], model.config)
        with torch.inference_mode():
            d, a = model(*inputs)
        td.append(d.numpy())
        ta.append(a.numpy())
        d, a = session.run(
            list(OUTPUT_NAMES), {n: t.numpy() for n, t in zip(names, inputs, strict=True)}
        )
        od.append(d)
        oa.append(a)
    return tuple(np.concatenate(x) for x in (td, ta, od, oa))  # type: ignore[return-value]


def _cosines(a: NDArray, b: NDArray) -> NDArray:
    """Row-wise cosine similarity."""
    num = (a * b).sum(axis=1)
    return num / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-30)


def check_parity(
    model: PlaceRecognitionNet,
    onnx_path: Path,
    clouds: NDArray[np.float32],
    thresholds: ParityThresholds = ParityThresholds(),
    *,
    batches: Sequence[int] = (1, 8),
    threads: int = 2,
) -> dict[str, Any]:
    """torch vs ORT figures per batch size; ``passed`` says whether every threshold holds."""
    model.eval()
    session = ort_session(onnx_path, threads)
    figures: dict[str, Any] = {"clouds": len(clouds), "batches": {}}
    ok = True
    ort_rows = {}
    for b in batches:
        td, ta, od, oa = _run_both(model, session, clouds, b)
        ort_rows[b] = od
        f = {
            "descriptor_max_abs": float(np.abs(td - od).max()),
            "descriptor_min_cosine": float(_cosines(td, od).min()),
            "attention_max_abs": float(np.abs(ta - oa).max()),
            "attention_mean_std": float(oa.std(axis=1).mean()),  # > 0: the map is not constant
        }
        figures["batches"][str(b)] = f
        t = thresholds
        ok &= f["descriptor_min_cosine"] >= t.descriptor_min_cosine
        ok &= t.descriptor_max_abs is None or f["descriptor_max_abs"] <= t.descriptor_max_abs
        ok &= t.attention_max_abs is None or f["attention_max_abs"] <= t.attention_max_abs
    first = ort_rows[batches[0]]
    figures["ort_batch_max_abs"] = float(max(np.abs(r - first).max() for r in ort_rows.values()))
    figures["thresholds"] = asdict(thresholds)
    figures["passed"] = bool(ok)
    return figures


def time_session(
    session: Any, model_config: NetworkConfig, batch: int = 1, repeats: int = 3
) -> float:
    """Best ms per cloud of ``session`` on synthetic clouds at ``batch``."""
    from service.pointcloud.grouping import group_batch

    feeds = group_batch(
        synthetic_clouds(batch, model_config.num_points, seed=3), model_config.grouping_params()
    )
    session.run(list(OUTPUT_NAMES), feeds)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        session.run(list(OUTPUT_NAMES), feeds)
        best = min(best, time.perf_counter() - t0)
    return best * 1e3 / batch
