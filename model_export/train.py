"""Training of PCAN and its baselines on a PointNetVLAD-layout benchmark (PCAN.md "Training").

One step = ``batch`` tuples ``[query, P positives, Nn negatives, (other negative)]`` forwarded
together (BN sees all their clouds, as the released code), lazy quadruplet or triplet loss, Adam.
Schedules: lr ``lr * 0.9 ** (epoch // 5)`` floored at 1e-5 (per epoch), BN momentum stepped by
queries seen. Every cloud is rotated about the up axis by U(-rotation, rotation); its grouping
comes from the on-disk cache (rotation keeps distances, so only ``points`` is rotated).
Negatives are random until ``hard_from_epoch``, then ``hard_k`` of them are the nearest to the
query in a descriptor cache of the training set (refreshed every ``cache_refresh_steps``) among
``hard_pool`` random negatives.

Outputs in ``out``: config.json, last.pt (resumable), best.pt (best eval AR@1%),
metrics.jsonl (one line per evaluation), eval_final.json.
"""

from __future__ import annotations

import json
import logging
import math
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator
from torch import Tensor
from tqdm import tqdm

from model_export.benchmark import EvalSets, Submap, TrainingSet
from model_export.grouping_cache import DEFAULT_CACHE_FOLDER, CloudInputs, GroupingCache
from model_export.layout import TRAIN_NEGATIVE_M, TRAIN_POSITIVE_M
from model_export.loss import (
    inbatch_contrastive_loss,
    inbatch_lazy_quadruplet_loss,
    lazy_quadruplet_loss,
    lazy_triplet_loss,
    split_tuples,
)
from model_export.network import (
    BN_MOMENTUM_STEP,
    NetworkConfig,
    PlaceRecognitionNet,
    bn_momentum_at,
    build_network,
    set_bn_momentum,
)
from model_export.network_embed import load_checkpoint, save_checkpoint

logger = logging.getLogger(__name__)

LOSSES = ("quadruplet", "triplet", "contrastive")
CHECKPOINT_FORMAT = 1


class TrainConfig(BaseModel):
    """Every setting of a training run; defaults are the released PCAN code. Frozen; unknown keys
    are refused, bounds declared, and the rules that tie fields together checked at creation."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # data
    data: str = "data/synth_medium"  # benchmark root
    dataset: str = "town"
    train_runs: list[str] | None = None  # None: every run
    eval_runs: list[str] | None = None  # None: the dataset's eval runs
    pos_m: float = Field(TRAIN_POSITIVE_M, gt=0)
    neg_m: float = Field(TRAIN_NEGATIVE_M, gt=0)
    cache_dir: str = ""  # "" = <data>/.grouping_cache
    cache_workers: int = Field(0, ge=0)  # processes for the grouping cache (0/1: in process)
    # network
    variant: str = "pcan"
    num_points: int = Field(4096, ge=1)
    num_centroids: int = Field(256, ge=1)
    network: dict[str, Any] = Field(default_factory=dict)  # further NetworkConfig fields
    # tuples and loss
    batch: int = Field(1, ge=1)  # queries per step (PCAN: 1, PointNetVLAD: 2)
    positives: int = Field(2, ge=1)
    negatives: int = Field(8, ge=1)  # PointNetVLAD: 18
    # quadruplet (+ other negative) | triplet | contrastive (inbatch)
    loss: Literal["quadruplet", "triplet", "contrastive"] = "quadruplet"
    margin1: float = Field(0.5, ge=0)
    margin2: float = Field(0.2, ge=0)
    temperature: float = Field(0.1, gt=0)  # contrastive loss (inbatch sampling only)
    # max |angle| about the up axis; 0 = no augmentation
    rotation: float = Field(math.pi / 2, ge=0, le=math.pi)
    # "tuple": released PCAN tuples (1 query, P pos, Nn neg, other) per batch entry;
    # "inbatch": places_per_step places x views_per_place views, every cloud a query, the other
    # places its negatives (far more loss terms per forward pass: the CPU recipe uses it)
    sampling: Literal["tuple", "inbatch"] = "tuple"
    places_per_step: int = Field(4, ge=1)
    views_per_place: int = Field(2, ge=1)
    # places of one in-batch step are this far apart (> neg_m + 2 pos_m)
    place_spacing_m: float = Field(75.0, gt=0)
    # 0: the step's places come from anywhere on the map (mostly far apart: easy negatives).
    # > 0: the first place is drawn as before and the others within this many metres of it
    # (still place_spacing_m apart), so the negatives are the near places retrieval confuses.
    place_near_m: float = Field(0.0, ge=0)
    # hard negatives
    hard_mining: bool = True
    hard_from_epoch: int = Field(6, ge=0)  # 0-based; released code: random while epoch <= 5
    hard_pool: int = Field(4000, ge=1)
    hard_k: int = Field(5, ge=0)  # PointNetVLAD: 10; capped at negatives
    cache_refresh_steps: int = Field(700, ge=1)  # steps between descriptor cache refreshes
    # optimisation and schedules
    epochs: int = Field(20, ge=1)
    max_steps_per_epoch: int = Field(0, ge=0)  # 0 = one step per usable query
    lr: float = Field(5e-5, gt=0)
    lr_decay: float = Field(0.9, gt=0, le=1)
    lr_decay_epochs: int = Field(5, ge=1)
    lr_floor: float = Field(1e-5, ge=0)
    # queries per BN momentum step (released: 200k)
    bn_decay_step: int = Field(BN_MOMENTUM_STEP, ge=1)
    # run
    out: str = "runs/pcan"
    seed: int = 0
    threads: int = Field(2, ge=0)  # torch intra-op threads; 0 = leave torch's default
    device: str = "auto"  # auto | cpu | cuda[:i]
    # "bf16": the training forward under autocast to bfloat16 (weights, Adam and the loss stay
    # float32; embeddings for evaluation stay float32). At two threads a step took 0.53x
    # float32's time on a 2-core AMX Xeon (all of it bf16; NetVLAD kept float32 gives back part
    # of that), but 4.5x float32's on an AVX2-only EPYC, which emulates it (LEARNING section 14).
    # "auto": bf16 where the device computes it natively, else fp32. "fp32" keeps a rebuild
    # byte-identical.
    precision: Literal["fp32", "bf16", "auto"] = "fp32"
    checkpoint_every: int = Field(500, ge=0)  # steps; 0 = only at epoch end
    eval_every: int = Field(1, ge=0)  # epochs; 0 = only at the end
    # Learning curves: every N global steps (and once before the first step), log
    # the loss, recall@1 on training places, on the held-out eval runs and on the real Oxford
    # submaps. 0 = off. Each point costs a few hundred embeddings.
    curve_every_steps: int = Field(0, ge=0)
    curve_train_submaps: int = Field(300, ge=0)  # training submaps for "recall on training places"
    curve_real: bool = True  # include the real Oxford cross-run recall when the data is there
    # a benchmark root (another town, e.g. a recipe's fresh town) whose eval sets every curve
    # point also scores (AR@1 / AR@5); "" = none
    curve_fresh: str = ""
    curve_fresh_dataset: str = "town"
    # NetVLAD centres: "random" (PointNetVLAD's and PCAN's released code) or "kmeans" (the
    # NetVLAD paper: k-means of the untrained backbone's features on vlad_init_clouds clouds)
    vlad_init: Literal["random", "kmeans"] = "random"
    # BN during training: "train" (batch statistics, running averages updated: the released
    # code) or "frozen" (every BN uses its running statistics and keeps them: an affine layer,
    # so training and embedding compute the same function)
    bn_mode: Literal["train", "frozen"] = "train"
    vlad_init_clouds: int = Field(48, ge=1)
    eval_batch: int = Field(8, ge=1)  # clouds per forward when embedding
    log_every: int = Field(50, ge=0)  # steps between loss log lines; 0 = none
    progress: bool = True

    @model_validator(mode="after")
    def _rules(self) -> TrainConfig:
        if self.sampling == "inbatch" and (self.places_per_step < 3 or self.views_per_place < 2):
            raise ValueError("inbatch sampling needs places_per_step >= 3, views_per_place >= 2")
        if self.loss == "contrastive" and self.sampling != "inbatch":
            raise ValueError("loss contrastive needs sampling inbatch")
        if self.sampling == "inbatch" and not self.place_spacing_m > 2 * self.pos_m:
            raise ValueError(
                f"place_spacing_m must be > 2 * pos_m = {2 * self.pos_m} (views of two places "
                f"must not be positives of each other), got {self.place_spacing_m}"
            )
        if self.place_near_m and not self.place_near_m > self.place_spacing_m:
            raise ValueError(
                f"place_near_m must be 0 or > place_spacing_m = {self.place_spacing_m}, "
                f"got {self.place_near_m}"
            )
        self.network_config()  # validates variant and network fields
        return self

    @property
    def other_negative(self) -> bool:
        """Whether tuples carry an "other negative" (quadruplet loss)."""
        return self.loss == "quadruplet"

    @property
    def tuple_size(self) -> int:
        """Clouds per tuple."""
        return 1 + self.positives + self.negatives + int(self.other_negative)

    def network_config(self) -> NetworkConfig:
        """The NetworkConfig this run trains."""
        kw = {"variant": self.variant, "num_points": self.num_points}
        kw["num_centroids"] = self.num_centroids
        return NetworkConfig.from_dict({**kw, **self.network})

    def cache_path(self) -> Path:
        """The grouping cache folder."""
        return Path(self.cache_dir) if self.cache_dir else Path(self.data) / DEFAULT_CACHE_FOLDER

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict."""
        return self.model_dump(mode="json")

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        """From a dict; unknown keys are an error that names the known ones."""
        unknown = sorted(set(d) - set(cls.model_fields))
        if unknown:
            raise ValueError(
                f"unknown TrainConfig keys {unknown}; known: {sorted(cls.model_fields)}"
            )
        return cls.model_validate(d)

    @classmethod
    def load(cls, path: Path | str) -> TrainConfig:
        """From a JSON file: a TrainConfig dict, or a config.json written by a run."""
        raw = json.loads(Path(path).read_text())
        if isinstance(raw, dict) and isinstance(raw.get("train"), dict):
            raw = raw["train"]
        if not isinstance(raw, dict):
            raise ValueError(f"{path}: a training config is a JSON object")
        raw = {k: v for k, v in raw.items() if not k.startswith("_")}  # "_comment" keys
        return cls.from_dict(raw)

    def override(self, **changes: Any) -> TrainConfig:
        """A validated copy with the given fields changed (None values are ignored)."""
        changes = {k: v for k, v in changes.items() if v is not None}
        unknown = sorted(set(changes) - set(type(self).model_fields))
        if unknown:
            raise ValueError(f"unknown TrainConfig keys {unknown}")
        return type(self).model_validate({**self.model_dump(), **changes})


# --- schedules ------------------------------------------------------------------------------------
def lr_at(epoch: int, cfg: TrainConfig) -> float:
    """Released-code lr: ``lr * decay ** (epoch // decay_epochs)``, at least ``lr_floor``."""
    return max(cfg.lr_floor, cfg.lr * cfg.lr_decay ** (epoch // cfg.lr_decay_epochs))


def bn_momentum_for(queries_seen: int, cfg: TrainConfig) -> float:
    """BN momentum after ``queries_seen`` queries; ``bn_decay_step`` rescales the 200k steps."""
    return bn_momentum_at(queries_seen * BN_MOMENTUM_STEP // cfg.bn_decay_step)


# --- tuples ---------------------------------------------------------------------------------------
def rotation_about_up(angles: NDArray[np.floating]) -> NDArray[np.float32]:
    """(B,) angles -> (B, 3, 3) rotations about z (the benchmark's up axis)."""
    c, s = np.cos(angles), np.sin(angles)
    r = np.zeros((len(angles), 3, 3), np.float64)
    r[:, 0, 0], r[:, 0, 1], r[:, 1, 0], r[:, 1, 1], r[:, 2, 2] = c, -s, s, c, 1.0
    return r.astype(np.float32)


def select_hard_negatives(
    query: NDArray[np.floating], candidates: NDArray[np.floating], k: int
) -> NDArray[np.int64]:
    """Rows of candidates (M, D) nearest to query (D,) in L2, nearest first -> (min(k, M),)."""
    d2 = ((np.asarray(candidates, np.float64) - np.asarray(query, np.float64)) ** 2).sum(axis=1)
    return np.argsort(d2, kind="stable")[:k].astype(np.int64)


def _choice(rng: np.random.Generator, pool: NDArray[np.int64], k: int) -> NDArray[np.int64]:
    """k random items of pool, without replacement when it is big enough."""
    if k <= 0:
        return np.empty(0, np.int64)
    if len(pool) == 0:
        raise ValueError("cannot sample from an empty pool")
    return rng.choice(pool, k, replace=len(pool) < k).astype(np.int64)


@dataclass(frozen=True)
class TupleIndices:
    """One training tuple as indices into the training set."""

    query: int
    positives: NDArray[np.int64]  # (P,)
    negatives: NDArray[np.int64]  # (Nn,)
    other: int | None

    def all(self) -> list[int]:
        """[query, positives, negatives, (other)] in the loss's layout."""
        tail = [] if self.other is None else [self.other]
        return [self.query, *self.positives.tolist(), *self.negatives.tolist(), *tail]


def sample_tuple(
    ts: TrainingSet,
    q: int,
    cfg: TrainConfig,
    rng: np.random.Generator,
    descriptors: NDArray[np.float32] | None = None,
) -> TupleIndices:
    """A tuple for query q; with ``descriptors`` (len(ts), D) hard_k negatives are mined."""
    # 1. Positives: random among the query's (queries have at least P of them).
    pos = _choice(rng, ts.positives[q], cfg.positives)

    # 2. Negatives: hard_k nearest to the query among hard_pool random ones, the rest random.
    all_neg = np.asarray(ts.negatives[q], np.int64)
    hard = np.empty(0, np.int64)
    k = min(cfg.hard_k, cfg.negatives)
    if descriptors is not None and k > 0:
        pool = rng.choice(all_neg, min(cfg.hard_pool, len(all_neg)), replace=False)
        hard = pool[select_hard_negatives(descriptors[q], descriptors[pool], k)]
    rest = np.setdiff1d(all_neg, hard, assume_unique=True)
    neg = np.concatenate([hard, _choice(rng, rest, cfg.negatives - len(hard))])

    other = _other_negative(ts, q, neg, all_neg, rng) if cfg.other_negative else None
    return TupleIndices(q, pos, neg, other)


def _other_negative(
    ts: TrainingSet,
    q: int,
    neg: NDArray[np.int64],
    all_neg: NDArray[np.int64],
    rng: np.random.Generator,
) -> int:
    """A submap that is not a positive of the query nor of any chosen negative.

    The released code excludes only those positives, so it may pick the query itself or a chosen
    negative (distance 0 to itself); we exclude both, and prefer a negative of the query (farther
    than neg_m); when a small dataset leaves none, any submap passing the released rule will do.
    """
    allowed = np.ones(len(ts), dtype=bool)
    allowed[ts.positives[q]] = False
    allowed[q] = False
    allowed[neg] = False
    for n in np.unique(neg):
        allowed[ts.positives[n]] = False
    strict = allowed.copy()
    strict[np.setdiff1d(np.arange(len(ts)), all_neg, assume_unique=True)] = False
    for cand in (np.flatnonzero(strict), np.flatnonzero(allowed)):
        if len(cand):
            return int(rng.choice(cand))
    raise ValueError(f"query {q}: no valid other negative (dataset too small?)")


# --- model inputs ---------------------------------------------------------------------------------
def stack_inputs(
    clouds: Sequence[CloudInputs], names: Sequence[str], device: torch.device
) -> list[Tensor]:
    """Per-cloud contract inputs -> batched tensors (B, ...) in forward's order, on device."""
    return [torch.from_numpy(np.stack([c[n] for c in clouds])).to(device) for n in names]


def rotate_points(points: Tensor, angles: NDArray[np.floating]) -> Tensor:
    """points (B, N, 3) rotated about z by angles (B,)."""
    r = torch.from_numpy(rotation_about_up(angles)).to(points.device)
    return torch.bmm(points, r.transpose(1, 2))


def inbatch_loss(desc: Tensor, cfg: TrainConfig) -> Tensor:
    """The configured in-batch loss of place-major descriptors (P * V, D)."""
    if cfg.loss == "contrastive":
        return inbatch_contrastive_loss(
            desc, cfg.places_per_step, cfg.views_per_place, cfg.temperature
        )
    return inbatch_lazy_quadruplet_loss(
        desc, cfg.places_per_step, cfg.views_per_place, cfg.margin1, cfg.margin2
    )


def embed_inputs(
    model: PlaceRecognitionNet,
    clouds: Sequence[CloudInputs],
    names: Sequence[str],
    device: torch.device,
    batch: int,
) -> NDArray[np.float32]:
    """Descriptors (len(clouds), D) with BN in eval mode; the model's mode is restored."""
    was_training = model.training
    model.eval()
    out = [np.empty((0, model.config.output_dim), np.float32)]
    try:
        with torch.inference_mode():
            for i in range(0, len(clouds), batch):
                desc, _ = model(*stack_inputs(clouds[i : i + batch], names, device))
                out.append(desc.float().cpu().numpy())
    finally:
        model.train(was_training)
    return np.concatenate(out)


def resolve_device(name: str) -> torch.device:
    """auto -> cuda when available, else cpu."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def native_bf16(device: torch.device) -> bool:
    """Whether ``device`` computes bfloat16 natively: a CUDA GPU that supports it, or a CPU with
    AMX or AVX-512 BF16 (read from /proc/cpuinfo; elsewhere, False)."""
    if device.type == "cuda":
        return bool(torch.cuda.is_bf16_supported())
    if device.type != "cpu":
        return False
    try:
        flags = Path("/proc/cpuinfo").read_text(errors="replace").split()
    except OSError:
        return False
    return "amx_bf16" in flags or "avx512_bf16" in flags


def resolve_precision(precision: str, device: torch.device) -> str:
    """TrainConfig.precision -> "fp32" | "bf16" on ``device``; "auto" asks native_bf16."""
    if precision == "auto":
        return "bf16" if native_bf16(device) else "fp32"
    return precision


def git_sha() -> str:
    """HEAD of the checkout holding this file, "unknown" outside a git repository."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


# --- the trainer ----------------------------------------------------------------------------------
@dataclass
class TrainState:
    """Counters saved in last.pt besides model and optimizer."""

    epoch: int = 0  # epoch in progress (0-based)
    step_in_epoch: int = 0  # next step of that epoch
    global_step: int = 0  # optimizer steps done
    best_ar1p: float = -1.0
    epoch_loss_sum: float = 0.0
    epoch_loss_n: int = 0
    desc_cache_step: int = -1  # global step of the last descriptor refresh, -1 = none


class Trainer:
    """Holds the data, model, optimizer and RNGs of one run; ``run()`` trains to the end."""

    def __init__(self, cfg: TrainConfig, *, resume: bool = False, command: str = "") -> None:
        self.cfg = cfg
        self.out = Path(cfg.out)
        self._fresh_sets: EvalSets | None = None  # curve_fresh's, built at the first curve point
        self.command = command or " ".join(["pcan", *sys.argv[1:]])
        if cfg.threads > 0:
            torch.set_num_threads(cfg.threads)
        self.device = resolve_device(cfg.device)
        self.precision = resolve_precision(cfg.precision, self.device)
        logger.info("training on %s, precision %s", self.device, self.precision)
        self.net_cfg = cfg.network_config()
        from service.pointcloud.grouping import contract_names

        self.names = contract_names(self.net_cfg.grouping_params())
        self.cache = GroupingCache(
            cfg.cache_path(), self.net_cfg.grouping_params(), self.net_cfg.num_points
        )
        self.ts: TrainingSet | None = None
        self.eval_sets: EvalSets | None = None
        self.queries = np.empty(0, np.int64)
        self.descriptors: NDArray[np.float32] | None = None

        # model, optimizer, RNGs: fresh from the seed, or from last.pt
        torch.manual_seed(cfg.seed)
        self.rng = np.random.default_rng(cfg.seed)
        self.model = build_network(self.net_cfg).to(self.device)
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=lr_at(0, cfg))
        self.state = TrainState()
        if resume:
            self._restore(self.out / "last.pt")
        elif (self.out / "last.pt").exists():
            raise FileExistsError(
                f"{self.out / 'last.pt'} exists: continue it with --resume or pick another --out"
            )

    # -- data --
    def load_data(self) -> None:
        """Training tuples, eval sets and the grouping cache of every cloud they use."""
        from model_export.benchmark import build_eval_sets, build_training_set

        cfg = self.cfg
        self.ts = build_training_set(cfg.data, cfg.dataset, cfg.train_runs, cfg.pos_m, cfg.neg_m)
        self.queries = self.ts.queries(min_positives=cfg.positives)
        if len(self.queries) == 0:
            raise ValueError(f"no training submap has {cfg.positives} positives")
        self.eval_sets = build_eval_sets(cfg.data, cfg.dataset, cfg.eval_runs)
        eval_maps = [s for run in self.eval_sets.runs for s in self.eval_sets.database[run]]
        paths = [s.path for s in self.ts.submaps] + [s.path for s in eval_maps]
        self.cache.build(paths, workers=cfg.cache_workers, progress=cfg.progress)

    def cloud(self, submap: Submap) -> CloudInputs:
        """Cached contract inputs of one submap."""
        return self.cache.load(submap.path)

    def steps_per_epoch(self) -> int:
        """Optimizer steps in one epoch."""
        per_step = self.cfg.places_per_step if self.cfg.sampling == "inbatch" else self.cfg.batch
        n = len(self.queries) // per_step
        if self.cfg.max_steps_per_epoch:
            n = min(n, self.cfg.max_steps_per_epoch)
        if n < 1:
            raise ValueError(f"{len(self.queries)} queries cannot fill a batch of {self.cfg.batch}")
        return n

    def epoch_order(self, epoch: int) -> NDArray[np.int64]:
        """The epoch's query order: a function of (seed, epoch) only, so resume replays it."""
        return np.random.default_rng([self.cfg.seed, epoch]).permutation(self.queries)

    # -- checkpoints --
    def _extra(self) -> dict[str, Any]:
        """Everything besides the model that last.pt needs to resume exactly."""
        cuda_rng = torch.cuda.get_rng_state_all() if torch.cuda.is_available() else []
        desc = None if self.descriptors is None else torch.from_numpy(self.descriptors)
        return {
            "format": CHECKPOINT_FORMAT,
            "train_config": self.cfg.to_dict(),
            "state": asdict(self.state),
            "optimizer": self.optimizer.state_dict(),
            "numpy_rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "cuda_rng": cuda_rng,
            "descriptors": desc,
            "git_sha": git_sha(),
        }

    def save(self, name: str = "last.pt", *, full: bool = True) -> Path:
        """Atomic checkpoint; ``full=False`` leaves out optimizer and RNGs (best.pt)."""
        self.out.mkdir(parents=True, exist_ok=True)
        path = self.out / name
        extra = self._extra()
        if not full:
            extra = {k: extra[k] for k in ("format", "train_config", "state", "git_sha")}
        model = self.model if self.device.type == "cpu" else _cpu_copy(self.model)
        save_checkpoint(path, model, self.net_cfg, **extra)
        return path

    def _restore(self, path: Path) -> None:
        """Model, optimizer, counters, RNG states and descriptor cache from last.pt."""
        if not path.is_file():
            raise FileNotFoundError(f"--resume: {path} does not exist")
        model, net_cfg, extra = load_checkpoint(path)
        if net_cfg != self.net_cfg:
            raise ValueError(
                f"{path} holds a {net_cfg} network, the config asks for {self.net_cfg}"
            )
        self.model.load_state_dict(model.state_dict())
        self.optimizer.load_state_dict(extra["optimizer"])
        self.state = TrainState(**extra["state"])
        self.rng.bit_generator.state = extra["numpy_rng"]
        torch.set_rng_state(extra["torch_rng"])
        if extra["cuda_rng"] and torch.cuda.is_available():
            torch.cuda.set_rng_state_all(extra["cuda_rng"])
        desc = extra["descriptors"]
        self.descriptors = None if desc is None else desc.numpy()
        logger.info(
            "resumed %s at epoch %d step %d (global step %d)",
            path,
            self.state.epoch,
            self.state.step_in_epoch,
            self.state.global_step,
        )

    def write_config(self, resumed: bool) -> None:
        """out/config.json: the effective config, network, git sha, command line."""
        self.out.mkdir(parents=True, exist_ok=True)
        doc = {
            "train": self.cfg.to_dict(),
            "network": self.net_cfg.to_dict(),
            "git_sha": git_sha(),
            "command": self.command,
            "resumed_at_step": self.state.global_step if resumed else None,
            "device": str(self.device),
            "threads": torch.get_num_threads(),
            "torch": torch.__version__,
            "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        tmp = self.out / "config.json.tmp"
        tmp.write_text(json.dumps(doc, indent=2) + "\n")
        os.replace(tmp, self.out / "config.json")

    # -- descriptors, evaluation --
    def refresh_descriptors(self) -> None:
        """Descriptor cache of the whole training set with the current model (eval mode)."""
        assert self.ts is not None
        t0 = time.perf_counter()
        clouds = [self.cloud(s) for s in self.ts.submaps]
        self.descriptors = embed_inputs(
            self.model, clouds, self.names, self.device, self.cfg.eval_batch
        )
        self.state.desc_cache_step = self.state.global_step
        logger.info(
            "descriptor cache refreshed: %d clouds in %.1f s",
            len(clouds),
            time.perf_counter() - t0,
        )

    def evaluate(self) -> Any:
        """The benchmark protocol on the eval sets with the current model -> EvalResult."""
        from model_export.evaluate import evaluate

        assert self.eval_sets is not None

        def embed(submaps: list[Submap]) -> NDArray[np.float32]:
            clouds = [self.cloud(s) for s in submaps]
            return embed_inputs(self.model, clouds, self.names, self.device, self.cfg.eval_batch)

        return evaluate(
            self.eval_sets,
            embed,
            name=self.cfg.variant,
            batch_size=self.cfg.eval_batch,
            progress=self.cfg.progress,
        )

    def init_vlad_kmeans(self, max_features: int = 50_000) -> None:
        """NetVLAD centres and assignment directions from k-means of backbone features."""
        from scipy.cluster.vq import kmeans2

        assert self.ts is not None
        subs = self.ts.submaps
        pick = np.unique(np.linspace(0, len(subs) - 1, self.cfg.vlad_init_clouds).astype(int))
        clouds = [self.cloud(subs[int(i)]) for i in pick]
        vlad = self.model.vlad
        was = self.model.training
        self.model.eval()
        feats = []
        with torch.inference_mode():
            for i in range(0, len(clouds), 8):
                points = stack_inputs(clouds[i : i + 8], self.names, self.device)[0]
                f = torch.nn.functional.normalize(self.model.backbone(points), dim=-1)
                feats.append(f.reshape(-1, f.shape[-1]).float().cpu())
        self.model.train(was)
        x = torch.cat(feats)
        g = torch.Generator().manual_seed(self.cfg.seed)
        x = x[torch.randperm(len(x), generator=g)[:max_features]].numpy().astype(np.float64)
        k = vlad.centers.shape[0]
        c, _ = kmeans2(x, k, minit="++", seed=self.cfg.seed, iter=20)
        c /= np.maximum(np.linalg.norm(c, axis=1, keepdims=True), 1e-12)
        centres = torch.from_numpy(c).float().to(vlad.centers.device)
        with torch.no_grad():
            vlad.centers.copy_(centres)
            # unit features and centres: the logit of cluster k is alpha * <f, c_k> (+ const)
            vlad.cluster_weights.copy_(centres.T * 10.0)
        logger.info("NetVLAD centres from k-means of %d features of %d clouds", len(x), len(clouds))

    def curve_point(self, window_loss: float | None) -> dict[str, Any]:
        """One learning-curve point -> a line of out/curve.jsonl (and the dict)."""
        from model_export.real_eval import cross_run_recall, evaluate_real, load_oxford

        assert self.ts is not None
        t0 = time.perf_counter()
        point: dict[str, Any] = {"global_step": self.state.global_step, "loss": window_loss}
        # recall on training places: a fixed spread of training submaps, cross-run, 25 m
        subs = self.ts.submaps
        pick = np.linspace(0, len(subs) - 1, min(self.cfg.curve_train_submaps, len(subs)))
        picked = [subs[int(i)] for i in np.unique(pick.astype(int))]
        desc = embed_inputs(self.model, [self.cloud(s) for s in picked], self.names, self.device, 8)
        tr = cross_run_recall(
            desc,
            tuple(s.run for s in picked),
            np.array([(s.northing, s.easting) for s in picked]),
        )
        point["train_recall@1"] = tr["recall@1"]
        result = self.evaluate()
        point["eval_ar@1"], point["eval_ar@1%"] = result.ar1, result.ar1p
        if self.cfg.curve_fresh:
            point["fresh_ar@1"], point["fresh_ar@5"] = self._fresh_recall()
        if self.cfg.curve_real:
            try:
                real = load_oxford(num_points=self.cfg.num_points)
            except FileNotFoundError:
                real = None
            if real is not None:
                was = self.model.training
                self.model.eval()
                try:
                    from model_export.network_embed import embed_clouds

                    with torch.inference_mode():
                        r = evaluate_real(lambda c: embed_clouds(self.model, c)[0], real)
                finally:
                    self.model.train(was)
                point["real_recall@1"], point["real_recall@5"] = r["recall@1"], r["recall@5"]
        point["seconds"] = round(time.perf_counter() - t0, 1)
        self.out.mkdir(parents=True, exist_ok=True)
        with open(self.out / "curve.jsonl", "a") as f:
            f.write(json.dumps(point) + "\n")
        logger.info("curve %s", point)
        return point

    def _fresh_recall(self) -> tuple[float, float]:
        """(AR@1, AR@5) on cfg.curve_fresh's eval sets, embedded in eval mode, float32."""
        from model_export.benchmark import build_eval_sets
        from model_export.evaluate import evaluate
        from model_export.network_embed import model_embed

        if self._fresh_sets is None:
            self._fresh_sets = build_eval_sets(self.cfg.curve_fresh, self.cfg.curve_fresh_dataset)
        embed = model_embed(self.model)
        r = evaluate(self._fresh_sets, embed, name="fresh", batch_size=32, progress=False)
        return r.ar1, r.ar5

    def _log_eval(self, result: Any, epoch: int, mean_loss: float | None) -> None:
        """Append a metrics.jsonl line; keep best.pt by AR@1%."""
        line = {
            "epoch": epoch,
            "global_step": self.state.global_step,
            "queries_seen": self.state.global_step * self.cfg.batch,
            "lr": lr_at(epoch, self.cfg),
            "train_loss": mean_loss,
            "ar@1": result.ar1,
            "ar@5": result.ar5,
            "ar@1%": result.ar1p,
            "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        with open(self.out / "metrics.jsonl", "a") as f:
            f.write(json.dumps(line) + "\n")
        logger.info(
            "epoch %d step %d: AR@1 %.2f AR@1%% %.2f (loss %s)",
            epoch,
            self.state.global_step,
            result.ar1,
            result.ar1p,
            "-" if mean_loss is None else f"{mean_loss:.4f}",
        )
        if result.ar1p > self.state.best_ar1p:
            self.state.best_ar1p = result.ar1p
            self.save("best.pt", full=False)

    # -- training --
    def train_step(self, tuples: Sequence[TupleIndices]) -> float:
        """One optimizer step on a batch of tuples -> loss."""
        assert self.ts is not None
        cfg = self.cfg
        clouds = [self.cloud(self.ts.submaps[i]) for t in tuples for i in t.all()]
        inputs = stack_inputs(clouds, self.names, self.device)
        if cfg.rotation > 0:
            angles = self.rng.uniform(-cfg.rotation, cfg.rotation, len(clouds))
            inputs[0] = rotate_points(inputs[0], angles)
        return self.step_on_inputs(inputs)

    def sample_places(self, order: NDArray[np.int64], start: int) -> list[int]:
        """Place-major submap indices: places_per_step queries place_spacing_m apart (within
        place_near_m of the first when that is set), each followed by its views."""
        assert self.ts is not None
        cfg = self.cfg
        xy = self._xy
        n = len(order)
        first = int(order[start % n])
        picked: list[int] = [first]
        # Candidates in epoch order after the first place, so a resumed run replays the pick;
        # near mode tries the places within place_near_m first and falls back to the rest.
        rest = order[(start + 1 + np.arange(n - 1)) % n]
        if cfg.place_near_m > 0:
            near = np.hypot(*(xy[rest] - xy[first]).T) <= cfg.place_near_m
            rest = np.concatenate([rest[near], rest[~near]])
        for q in rest.tolist():
            if all(np.hypot(*(xy[q] - xy[p])) > cfg.place_spacing_m for p in picked):
                picked.append(int(q))
                if len(picked) == cfg.places_per_step:
                    break
        if len(picked) < cfg.places_per_step:
            raise ValueError(
                f"cannot find {cfg.places_per_step} places {cfg.place_spacing_m} m apart"
            )
        out: list[int] = []
        for q in picked:
            out += [q, *_choice(self.rng, self.ts.positives[q], cfg.views_per_place - 1).tolist()]
        return out

    @property
    def _xy(self) -> NDArray[np.float64]:
        if getattr(self, "_xy_cache", None) is None:
            assert self.ts is not None
            self._xy_cache = np.array([(s.northing, s.easting) for s in self.ts.submaps])
        return self._xy_cache

    def train_step_inbatch(self, indices: Sequence[int]) -> float:
        """One optimizer step on a place-major in-batch set of clouds -> loss."""
        assert self.ts is not None
        cfg = self.cfg
        clouds = [self.cloud(self.ts.submaps[i]) for i in indices]
        inputs = stack_inputs(clouds, self.names, self.device)
        if cfg.rotation > 0:
            angles = self.rng.uniform(-cfg.rotation, cfg.rotation, len(clouds))
            inputs[0] = rotate_points(inputs[0], angles)
        self._train_mode()
        with self._autocast():
            desc, _ = self.model(*inputs)
        loss = inbatch_loss(desc.float(), cfg)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        return float(loss.detach())

    def step_on_inputs(self, inputs: Sequence[Tensor]) -> float:
        """Forward, loss, backward and Adam on batched contract inputs (B * T clouds)."""
        cfg = self.cfg
        self._train_mode()
        with self._autocast():
            desc, _ = self.model(*inputs)
        q, pos, neg, other = split_tuples(
            desc.float(), cfg.positives, cfg.negatives, cfg.other_negative
        )
        if other is None:
            loss = lazy_triplet_loss(q, pos, neg, cfg.margin1)
        else:
            loss = lazy_quadruplet_loss(q, pos, neg, other, cfg.margin1, cfg.margin2)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        return float(loss.detach())

    def _autocast(self) -> torch.autocast:
        """The training forward's precision context (a no-op for fp32)."""
        bf16 = self.precision == "bf16"
        return torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=bf16)

    def _train_mode(self) -> None:
        """Train mode, with BN frozen to its running statistics when bn_mode is "frozen"."""
        self.model.train()
        if self.cfg.bn_mode == "frozen":
            for m in self.model.modules():
                if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
                    m.eval()

    def _hard(self, epoch: int) -> bool:
        return self.cfg.hard_mining and epoch >= self.cfg.hard_from_epoch

    def run(self, *, stop_after_steps: int | None = None) -> dict[str, Any] | None:
        """Train until cfg.epochs (or stop_after_steps global steps); returns the final eval."""
        cfg, st = self.cfg, self.state
        resumed = st.global_step > 0 or st.epoch > 0
        self.write_config(resumed)
        if self.ts is None:
            self.load_data()
        assert self.ts is not None
        steps = self.steps_per_epoch()
        tuple_clouds = (
            cfg.places_per_step * cfg.views_per_place
            if cfg.sampling == "inbatch"
            else cfg.batch * cfg.tuple_size
        )
        logger.info(
            "training %s: %d queries, %d steps/epoch x %d epochs, %d clouds/step, device %s, "
            "%d threads",
            cfg.variant,
            len(self.queries),
            steps,
            cfg.epochs,
            tuple_clouds,
            self.device,
            torch.get_num_threads(),
        )

        if (
            cfg.vlad_init == "kmeans"
            and st.global_step == 0
            and self.model.config.variant != "pn_max"
        ):
            self.init_vlad_kmeans()
        if cfg.curve_every_steps and st.global_step == 0:
            self.curve_point(None)  # the untrained network, in the same curve
        curve_window: list[float] = []
        while st.epoch < cfg.epochs:
            epoch = st.epoch
            for group in self.optimizer.param_groups:
                group["lr"] = lr_at(epoch, cfg)
            order = self.epoch_order(epoch)
            bar = tqdm(
                total=steps,
                initial=st.step_in_epoch,
                desc=f"epoch {epoch + 1}/{cfg.epochs}",
                unit="step",
                disable=not cfg.progress,
            )
            t0, done, window = time.perf_counter(), 0, []
            with bar:
                while st.step_in_epoch < steps:
                    # 1. Schedules and, when mining, a fresh enough descriptor cache.
                    set_bn_momentum(self.model, bn_momentum_for(st.global_step * cfg.batch, cfg))
                    hard = self._hard(epoch)
                    stale = st.global_step - st.desc_cache_step >= cfg.cache_refresh_steps
                    if hard and (self.descriptors is None or stale):
                        self.refresh_descriptors()
                    # 2. The batch's tuples (or in-batch places), then one step.
                    if cfg.sampling == "inbatch":
                        i = st.step_in_epoch * cfg.places_per_step
                        loss = self.train_step_inbatch(self.sample_places(order, i))
                    else:
                        i = st.step_in_epoch * cfg.batch
                        desc = self.descriptors if hard else None
                        tuples = [
                            sample_tuple(self.ts, int(q), cfg, self.rng, desc)
                            for q in order[i : i + cfg.batch]
                        ]
                        loss = self.train_step(tuples)
                    st.global_step += 1
                    st.step_in_epoch += 1
                    st.epoch_loss_sum += loss
                    st.epoch_loss_n += 1
                    done += 1
                    window.append(loss)
                    curve_window.append(loss)
                    if cfg.curve_every_steps and st.global_step % cfg.curve_every_steps == 0:
                        self.curve_point(float(np.mean(curve_window)))
                        curve_window = []
                    rate = done * tuple_clouds / max(time.perf_counter() - t0, 1e-9)
                    bar.set_postfix(loss=f"{loss:.4f}", clouds_s=f"{rate:.2f}")
                    bar.update()
                    if cfg.log_every and st.global_step % cfg.log_every == 0:
                        logger.info(
                            "step %d: mean loss %.4f over %d steps, %.2f clouds/s",
                            st.global_step,
                            float(np.mean(window)),
                            len(window),
                            rate,
                        )
                        window = []
                    # 3. Periodic checkpoint; an early stop (tests, time-boxed runs) also saves.
                    mid_epoch = st.step_in_epoch < steps  # the epoch end saves anyway
                    due = cfg.checkpoint_every and st.global_step % cfg.checkpoint_every == 0
                    stop = stop_after_steps is not None and st.global_step >= stop_after_steps
                    if mid_epoch and (due or stop):
                        self.save()
                    if mid_epoch and stop:
                        return None
            # 4. Epoch end: evaluate when due, checkpoint, next epoch.
            mean_loss = st.epoch_loss_sum / max(st.epoch_loss_n, 1)
            final = epoch + 1 == cfg.epochs
            if (cfg.eval_every and (epoch + 1) % cfg.eval_every == 0) or final:
                result = self.evaluate()
                self._log_eval(result, epoch, mean_loss)
                if final:
                    self._write_final(result)
            else:
                logger.info("epoch %d: mean loss %.4f", epoch, mean_loss)
            st.epoch, st.step_in_epoch = epoch + 1, 0
            st.epoch_loss_sum, st.epoch_loss_n = 0.0, 0
            self.save()
            if final:
                return json.loads((self.out / "eval_final.json").read_text())
            if stop_after_steps is not None and st.global_step >= stop_after_steps:
                return None
        logger.info("nothing to do: %s is already at epoch %d", self.out / "last.pt", st.epoch)
        return None

    def _write_final(self, result: Any) -> None:
        """out/eval_final.json: the protocol's report plus where the run stands."""
        doc = result.to_json()
        doc["global_step"] = self.state.global_step
        doc["epochs"] = self.cfg.epochs
        doc["checkpoint"] = "last.pt"
        doc["best_ar@1%"] = self.state.best_ar1p
        (self.out / "eval_final.json").write_text(json.dumps(doc, indent=2) + "\n")


def _cpu_copy(model: PlaceRecognitionNet) -> PlaceRecognitionNet:
    """A CPU copy of a model (checkpoints are device-free)."""
    copy = build_network(model.config)
    copy.load_state_dict({k: v.detach().cpu() for k, v in model.state_dict().items()})
    return copy


def train(
    cfg: TrainConfig,
    *,
    resume: bool = False,
    stop_after_steps: int | None = None,
    command: str = "",
) -> dict[str, Any] | None:
    """Train a run described by cfg (see Trainer); returns eval_final.json's content, if any."""
    trainer = Trainer(cfg, resume=resume, command=command)
    return trainer.run(stop_after_steps=stop_after_steps)
