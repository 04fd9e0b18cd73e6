"""Head-only training on cached backbone features: the fast experiment loop.

A full PCAN step forwards and backwards ~8 GFLOP per cloud; on 2 CPU cores that is 10-30 s per
8-cloud step, so a learning curve of a few hundred steps takes hours. Here the frozen part of the
network runs once per cloud: every cloud's input to the backbone's last layer (N, 128) and its
attention (N,) are computed in eval mode and kept in a memory-mapped file, and only the head
trains:

- ``--trainable vlad``: NetVLAD (assignment, centres, FC, gating). Exact: the head computes what
  the full network computes (tested to 1e-5), so the curve is the network's.
- ``--trainable last``: also the backbone's last 128 -> 1024 layer. The attention stays the one
  of the initial features (PCAN's attention branch reads the features), so the curve is an
  approximation; the final line re-scores the real submaps through the full network.
- ``--trainable attention`` (PCAN): NetVLAD and the whole attention branch. The backbone is
  frozen, so its features come from the bank and the attention is recomputed from them and the
  cloud's cached grouping every step: exact again, two to four times the cost of ``vlad``.
  ``--attention-lr`` gives the branch its own rate. Every curve point also tracks mean attention
  on stable minus unstable classes (the attention claim).

``--init CKPT`` starts from a trained network instead of a fresh one (e.g. the shipped demo's
``model_export.graft`` of a PointNetVLAD, whose attention is 0.5 everywhere): with ``--trainable
attention`` the backbone it learned stays and only NetVLAD and the attention train.
``--attention-labels L`` adds L x binary cross-entropy of each training point's attention
against its class in the town's labels (1 on buildings and poles, 0 on vehicles, pedestrians and
vegetation, other classes free): supervised attention, not the paper's emergent kind, so its
figures say which it is.

``--oracle-attention W...`` trains nothing: it scores the held-out runs with attention taken from
the town's labels (W on vehicles, pedestrians and vegetation), i.e. whether retrieval on this data
rewards PCAN's claim at all.

Loss and sampling are the trainer's in-batch ones (``loss=contrastive|quadruplet``, places near
each other with ``place_near_m``); BN is frozen (eval mode) throughout. The result is an ordinary
checkpoint (``OUT/head.pt``) for ``pcan export`` and ``model_export.real_eval --checkpoint``.

    python -m model_export.head_train --config model_export/recipes/head_pcan_pb_oxseason.json \\
        --steps 600 --curve-every 50
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from numpy.typing import NDArray
from torch import Tensor
from tqdm import tqdm

from model_export.train import TrainConfig, Trainer, inbatch_loss, stack_inputs

logger = logging.getLogger(__name__)

TRAINABLE = ("vlad", "last", "attention")


class FeatureBank:
    """Per cloud: the input of the backbone's last layer (N, C) float32 and attention (N,)."""

    def __init__(self, trainer: Trainer, folder: Path) -> None:
        self.trainer = trainer
        self.folder = folder
        self.rows: dict[str, int] = {}
        self.hidden: NDArray[np.float32] | None = None  # memmap (M, N, C)
        self.att: NDArray[np.float32] | None = None  # (M, N)

    @torch.inference_mode()
    def _features(self, inputs: list[Tensor]) -> tuple[Tensor, Tensor]:
        """Contract inputs (B, ...) -> last-layer input (B, N, C), attention (B, N)."""
        model = self.trainer.model
        points = inputs[0]
        bb = model.backbone
        x = torch.bmm(points, bb.input_tnet(points))
        f = bb.mlp1(x)
        f = torch.bmm(f, bb.feature_tnet(f))
        hidden = bb.mlp2[:-1](f)
        feats = F.normalize(bb.mlp2[-1](hidden), dim=-1)
        if model.attention is None:
            att = torch.ones_like(points[..., 0])
        elif model.config.variant == "pcan":
            att = model.attention(points, feats, inputs[1], tuple(inputs[2:5]), *inputs[5:7])
        else:
            att = model.attention(points, feats)
        return hidden, att

    def fingerprint(self) -> str:
        """sha256 of every weight the bank depends on (backbone and attention) and the keys."""
        import hashlib

        h = hashlib.sha256()
        for name, t in sorted(self.trainer.model.state_dict().items()):
            if name.startswith(("backbone.", "attention.")):
                h.update(name.encode())
                h.update(t.detach().cpu().contiguous().numpy().tobytes())
        return h.hexdigest()

    def build(self, keyed_inputs: list[tuple[str, Any]], batch: int = 8) -> None:
        """Compute the bank for (key, contract-input getter) pairs; keys must be unique. A bank
        in the folder with the same keys and fingerprint is reused instead."""
        keys = [k for k, _ in keyed_inputs]
        if len(set(keys)) != len(keys):
            raise ValueError("duplicate feature-bank keys")
        model, names, device = self.trainer.model, self.trainer.names, self.trainer.device
        model.eval()
        self.folder.mkdir(parents=True, exist_ok=True)
        meta_path = self.folder / "bank.json"
        meta = {"fingerprint": self.fingerprint(), "keys": keys}
        if meta_path.is_file() and json.loads(meta_path.read_text()) == meta:
            self.hidden = np.load(self.folder / "hidden.npy", mmap_mode="r")
            self.att = np.load(self.folder / "att.npy")
            self.rows = {k: j for j, k in enumerate(keys)}
            logger.info("feature bank: %d clouds reused from %s", len(keys), self.folder)
            return
        meta_path.unlink(missing_ok=True)
        n, c = self.trainer.net_cfg.num_points, model.backbone.mlp2[-1].linear.in_features
        m = len(keyed_inputs)
        hidden = np.lib.format.open_memmap(
            self.folder / "hidden.npy", mode="w+", dtype=np.float32, shape=(m, n, c)
        )
        att = np.zeros((m, n), np.float32)
        t0 = time.perf_counter()
        bar = tqdm(range(0, m, batch), desc="feature bank", disable=not self.trainer.cfg.progress)
        for i in bar:
            part = keyed_inputs[i : i + batch]
            inputs = stack_inputs([get() for _, get in part], names, device)
            h, a = self._features(inputs)
            hidden[i : i + len(part)] = h.float().cpu().numpy()
            att[i : i + len(part)] = a.float().cpu().numpy()
        hidden.flush()
        np.save(self.folder / "att.npy", att)
        meta_path.write_text(json.dumps(meta))  # last: a bank without it is rebuilt
        self.hidden, self.att = hidden, att
        self.rows = {k: j for j, k in enumerate(keys)}
        logger.info("feature bank: %d clouds in %.1f s", m, time.perf_counter() - t0)

    def take(self, keys: list[str]) -> tuple[Tensor, Tensor]:
        """Rows for keys -> hidden (B, N, C), attention (B, N) tensors on the device."""
        assert self.hidden is not None and self.att is not None
        idx = [self.rows[k] for k in keys]
        dev = self.trainer.device
        return (
            torch.from_numpy(np.ascontiguousarray(self.hidden[idx])).to(dev),
            torch.from_numpy(self.att[idx]).to(dev),
        )


def real_cloud_inputs(clouds: NDArray[np.float32], net_cfg: Any) -> list[dict[str, NDArray]]:
    """Preprocessed clouds (M, N, 3) -> per-cloud contract inputs, as the grouping cache holds."""
    from service.pointcloud.grouping import group_batch

    params = net_cfg.grouping_params()
    out = []
    for c in clouds:
        g = group_batch(np.ascontiguousarray(c[None], dtype=np.float32), params)
        out.append({k: v[0] for k, v in g.items()})
    return out


def vlad_descriptors(model: torch.nn.Module, hidden: Tensor, weight: Tensor | None) -> Tensor:
    """Descriptors (B, 256) from the cached last-layer input (B, N, C) and per-point NetVLAD
    weights (B, N), or None for uniform weights."""
    feats = F.normalize(model.backbone.mlp2[-1](hidden), dim=-1)
    return F.normalize(model.vlad(feats, weight), dim=1)


def head_descriptors(model: torch.nn.Module, hidden: Tensor, att: Tensor) -> Tensor:
    """The network's descriptor from the cached last-layer input and attention (B, 256)."""
    weight = None if model.config.variant == "pointnetvlad" else att
    return vlad_descriptors(model, hidden, weight)


class HeadTrainer:
    """In-batch training of the head on a FeatureBank; learning-curve points in one run."""

    def __init__(
        self,
        cfg: TrainConfig,
        trainable: str = "vlad",
        bank: Path | None = None,
        attention_lr: float | None = None,
        init: Path | None = None,
        attention_labels: float = 0.0,
        attention_bn: str = "frozen",
        attention_targets: tuple[float, float] = (1.0, 0.0),
    ) -> None:
        """``attention_lr``: Adam's rate for the attention branch (``trainable=attention``;
        None: ``cfg.lr``). The attention scales NetVLAD's assignments, so its gradient is small
        and at the head's rate it barely moves (LEARNING.md section 6). ``init``: a checkpoint
        of the same network to start from (no k-means centres then). ``attention_labels``: the
        weight of the supervised attention term (``trainable=attention`` only), whose targets
        are ``attention_targets`` (stable, unstable).
        ``attention_bn="batch"``: the attention branch's BatchNorms normalise by the step's batch
        statistics while it trains (the paper's mode; the backbone's stay frozen), and their
        running statistics are re-estimated over the training clouds at the end. Frozen at
        their initial statistics (mean 0, var 1) the branch's activations are tiny, and at an
        attention rate of 1e-2 its output became one value for every point (LEARNING.md
        section 10)."""
        if trainable not in TRAINABLE:
            raise ValueError(f"trainable must be one of {TRAINABLE}, got {trainable!r}")
        if cfg.sampling != "inbatch":
            raise ValueError("head training uses in-batch sampling (sampling=inbatch)")
        if cfg.variant == "pn_max":
            raise ValueError("pn_max has no NetVLAD head")
        if trainable == "attention" and cfg.variant != "pcan":
            raise ValueError("trainable=attention needs variant=pcan (the contextual attention)")
        if attention_labels < 0:
            raise ValueError(f"attention_labels must be >= 0, got {attention_labels}")
        if attention_labels and trainable != "attention":
            raise ValueError("attention_labels needs trainable=attention")
        if attention_bn not in ("frozen", "batch"):
            raise ValueError(f"attention_bn must be frozen or batch, got {attention_bn!r}")
        if attention_bn == "batch" and trainable != "attention":
            raise ValueError("attention_bn=batch needs trainable=attention")
        self.attention_bn = attention_bn
        if not all(0.0 <= t <= 1.0 for t in attention_targets):
            raise ValueError(f"attention_targets must be within 0..1, got {attention_targets}")
        self.attention_target_values = tuple(float(t) for t in attention_targets)
        self.cfg = cfg
        self.trainable = trainable
        self.trainer = Trainer(cfg)
        self.trainer.load_data()
        self.init = init
        if init is not None:
            self._load_init(init)
        elif cfg.vlad_init == "kmeans":
            self.trainer.init_vlad_kmeans()
        self.model = self.trainer.model
        self.attention_labels = float(attention_labels)
        self._targets: dict[str, tuple[Tensor, Tensor]] = {}  # submap -> (target, mask) (N,)
        self.model.eval()  # BN frozen, dropout off: the head computes the embedding function
        params = list(self.model.vlad.parameters())
        groups: list[dict[str, Any]] = [{"params": params, "lr": cfg.lr}]
        if trainable == "last":
            params += list(self.model.backbone.mlp2[-1].parameters())
        elif trainable == "attention":
            att = list(self.model.attention.parameters())
            groups.append({"params": att, "lr": cfg.lr if attention_lr is None else attention_lr})
        elif attention_lr is not None:
            raise ValueError("attention_lr needs trainable=attention")
        for p in self.model.parameters():
            p.requires_grad_(False)
        for g in groups:
            for p in g["params"]:
                p.requires_grad_(True)
        self.optimizer = torch.optim.Adam(groups)
        self.bank = FeatureBank(self.trainer, bank or Path(cfg.out) / "bank")
        self.out = Path(cfg.out)
        self.step = 0
        self.descriptors: NDArray[np.float32] | None = None
        self.getters: dict[str, Any] = {}  # bank key -> contract inputs of that cloud
        self._classes: NDArray[np.str_] | None = None

    def _load_init(self, path: Path) -> None:
        """Weights of a checkpoint of this network (same NetworkConfig) into the trainer's."""
        from model_export.network_embed import load_checkpoint

        model, net_cfg, _ = load_checkpoint(path)
        if net_cfg != self.trainer.net_cfg:
            raise ValueError(
                f"--init {path} holds a {net_cfg} network, the config asks for "
                f"{self.trainer.net_cfg}"
            )
        self.trainer.model.load_state_dict(model.state_dict())
        logger.info("head training starts from %s", path)

    def _attention_bns(self) -> list[torch.nn.BatchNorm1d]:
        return [m for m in self.model.attention.modules() if isinstance(m, torch.nn.BatchNorm1d)]

    def _set_attention_bn(self, batch_stats: bool) -> None:
        """The attention branch's BNs by batch statistics (train) or running ones (eval)."""
        if self.attention_bn == "batch":
            for bn in self._attention_bns():
                bn.train(batch_stats)

    @torch.no_grad()
    def recalibrate_attention_bn(self, batch: int = 8) -> None:
        """Running statistics of the attention branch's BNs as the mean over every training
        cloud's batch statistics (no weights change), so eval mode computes what training saw."""
        tr = self.trainer
        assert tr.ts is not None
        bns = self._attention_bns()
        momenta = [bn.momentum for bn in bns]
        for bn in bns:
            bn.reset_running_stats()
            bn.momentum = None  # cumulative average
        self._set_attention_bn(True)
        keys = [str(s.path) for s in tr.ts.submaps]
        for i in range(0, len(keys), batch):
            self.descriptors_of(keys[i : i + batch])
        self._set_attention_bn(False)
        for bn, m in zip(bns, momenta, strict=True):
            bn.momentum = m

    def attention_targets(self, submap: Any, n: int) -> tuple[Tensor, Tensor]:
        """Supervised attention of a labelled submap's n points: target (N,) float32 (by
        default 1 on stable and 0 on unstable classes: ``attention_targets``), and mask (N,)
        bool of the points that have one."""
        from model_export.attention_report import GROUPS

        key = str(submap.path)
        if key not in self._targets:
            if not submap.labels_path.is_file():
                raise ValueError(f"--attention-labels needs labelled submaps: {key} has none")
            names = self._point_classes(submap, n)
            stable = np.isin(names, GROUPS["stable"])
            mask = stable | np.isin(names, GROUPS["unstable"])
            hi, lo = self.attention_target_values
            self._targets[key] = (
                torch.from_numpy(np.where(stable, hi, lo).astype(np.float32)),
                torch.from_numpy(mask),
            )
        return self._targets[key]

    def build_bank(self) -> None:
        """Features of every training, eval and real cloud the curve uses."""
        from model_export.real_eval import load_oxford

        tr = self.trainer
        assert tr.ts is not None and tr.eval_sets is not None
        keyed: list[tuple[str, Any]] = []
        seen: set[str] = set()
        subs = list(tr.ts.submaps) + [
            s for run in tr.eval_sets.runs for s in tr.eval_sets.database[run]
        ]
        for s in subs:
            if str(s.path) not in seen:
                seen.add(str(s.path))
                keyed.append((str(s.path), lambda s=s: tr.cloud(s)))
        self.real = None
        if self.cfg.curve_real:
            try:
                self.real = load_oxford(num_points=self.cfg.num_points)
            except FileNotFoundError:
                self.real = None
        if self.real is not None:
            real_inputs = real_cloud_inputs(self.real.clouds, tr.net_cfg)
            for i, inputs in enumerate(real_inputs):
                keyed.append((f"real:{i}", lambda x=inputs: x))
        self.bank.build(keyed, batch=self.cfg.eval_batch)
        self.getters = dict(keyed)

    def descriptors_of(self, keys: list[str]) -> tuple[Tensor, Tensor]:
        """Banked clouds -> (descriptors (B, 256), attention (B, N)) of the current head; with
        ``trainable=attention`` the attention is recomputed from the cached grouping."""
        h, att = self.bank.take(keys)
        if self.trainable != "attention":
            return head_descriptors(self.model, h, att), att
        tr, model = self.trainer, self.model
        inputs = stack_inputs([self.getters[k]() for k in keys], tr.names, tr.device)
        feats = F.normalize(model.backbone.mlp2[-1](h), dim=-1)
        att = model.attention(inputs[0], feats, inputs[1], tuple(inputs[2:5]), *inputs[5:7])
        return F.normalize(model.vlad(feats, att), dim=1), att

    @torch.inference_mode()
    def embed(self, keys: list[str], batch: int = 32) -> NDArray[np.float32]:
        """Head descriptors of banked clouds (len(keys), 256)."""
        out = [np.empty((0, self.model.config.output_dim), np.float32)]
        for i in range(0, len(keys), batch):
            out.append(self.descriptors_of(keys[i : i + batch])[0].float().cpu().numpy())
        return np.concatenate(out)

    def _labelled_eval_maps(self, count: int | None = None) -> list[Any]:
        """Held-out database submaps that carry labels, ``count`` of them spread over the runs."""
        tr = self.trainer
        assert tr.eval_sets is not None
        subs = [s for run in tr.eval_sets.runs for s in tr.eval_sets.database[run]]
        subs = [s for s in subs if s.labels_path.is_file()]
        if count is not None and subs:
            pick = np.unique(np.linspace(0, len(subs) - 1, count).astype(int))
            subs = [subs[int(i)] for i in pick]
        return subs

    def _point_classes(self, submap: Any, n: int) -> NDArray[np.str_]:
        """Class name of each of the network's n points of a labelled submap (n,)."""
        from model_export.benchmark import load_info, read_labels
        from model_export.grouping_cache import fit_indices

        if self._classes is None:
            self._classes = np.asarray(load_info(self.cfg.data, self.cfg.dataset).classes)
        labels = read_labels(submap)
        return self._classes[labels[fit_indices(len(labels), n)]]

    @torch.inference_mode()
    def attention_gap(self, count: int = 64) -> float | None:
        """Mean attention on stable minus unstable classes over ``count`` labelled held-out
        database submaps spread over the eval runs (None without labels or attention)."""
        from model_export.attention_report import GROUPS

        if self.model.attention is None:
            return None
        subs = self._labelled_eval_maps(count)
        if not subs:
            return None
        sums = dict.fromkeys(GROUPS, 0.0)
        counts = dict.fromkeys(GROUPS, 0)
        for i in range(0, len(subs), 16):
            part = subs[i : i + 16]
            att = self.descriptors_of([str(s.path) for s in part])[1].float().cpu().numpy()
            for s, a in zip(part, att, strict=True):
                names = self._point_classes(s, a.shape[0])
                for group, members in GROUPS.items():
                    m = np.isin(names, members)
                    sums[group] += float(a[m].sum())
                    counts[group] += int(m.sum())
        if not counts["stable"] or not counts["unstable"]:
            return None
        return sums["stable"] / counts["stable"] - sums["unstable"] / counts["unstable"]

    @torch.inference_mode()
    def oracle_embed(self, keys: list[str], stable: float, unstable: float) -> NDArray[np.float32]:
        """Descriptors (len(keys), 256) of labelled banked clouds with the attention taken from
        their labels: ``stable`` on buildings and poles, ``unstable`` on vehicles, pedestrians
        and vegetation, 1 on the rest. What the head would score if attention were PCAN's claim."""
        from model_export.attention_report import GROUPS

        assert self.trainer.eval_sets is not None
        by_path = {str(s.path): s for s in self._labelled_eval_maps()}
        missing = [k for k in keys if k not in by_path]
        if missing:
            raise ValueError(f"oracle attention needs labels: {missing[0]} has none")
        out = [np.empty((0, self.model.config.output_dim), np.float32)]
        for i in range(0, len(keys), 32):
            part = keys[i : i + 32]
            h, _ = self.bank.take(part)
            rows = []
            for k in part:
                names = self._point_classes(by_path[k], h.shape[1])
                a = np.ones(h.shape[1], np.float32)
                a[np.isin(names, GROUPS["stable"])] = stable
                a[np.isin(names, GROUPS["unstable"])] = unstable
                rows.append(a)
            att = torch.from_numpy(np.stack(rows)).to(h.device)
            out.append(vlad_descriptors(self.model, h, att).float().cpu().numpy())
        return np.concatenate(out)

    def oracle_attention(self, weights: list[float]) -> list[dict[str, Any]]:
        """Held-out AR@1 / AR@5 of the current head with the network's attention, with uniform
        attention, with each weight on the unstable classes, and the control (the smallest weight
        on the stable classes instead). Says whether retrieval on this town rewards PCAN's claim."""
        from model_export.evaluate import evaluate

        tr = self.trainer
        assert tr.eval_sets is not None
        if not self._labelled_eval_maps():
            raise ValueError("oracle attention needs labelled held-out submaps (a synthetic town)")
        cases: list[tuple[str, float | None, float | None]] = [("network", None, None)]
        cases.append(("uniform", 1.0, 1.0))
        cases += [(f"unstable x{w:g}", 1.0, w) for w in weights if w != 1.0]
        cases.append((f"control: stable x{min(weights):g}", min(weights), 1.0))
        rows = []
        for name, stable, unstable in cases:
            if stable is None or unstable is None:
                fn = lambda ss: self.embed([str(s.path) for s in ss])  # noqa: E731
            else:
                fn = lambda ss, a=stable, b=unstable: self.oracle_embed(  # noqa: E731
                    [str(s.path) for s in ss], a, b
                )
            r = evaluate(tr.eval_sets, fn, name=name, batch_size=64, progress=False)
            rows.append({"attention": name, "eval_ar@1": r.ar1, "eval_ar@5": r.ar5})
            logger.info("oracle attention %s: AR@1 %.2f AR@5 %.2f", name, r.ar1, r.ar5)
        return rows

    def curve_point(self, loss: float | None) -> dict[str, Any]:
        """Train-place recall@1, held-out AR@1 and real recall of the current head."""
        from model_export.evaluate import evaluate
        from model_export.real_eval import cross_run_recall

        tr = self.trainer
        assert tr.ts is not None and tr.eval_sets is not None
        t0 = time.perf_counter()
        point: dict[str, Any] = {"global_step": self.step, "loss": loss}
        subs = tr.ts.submaps
        pick = np.linspace(0, len(subs) - 1, min(self.cfg.curve_train_submaps, len(subs)))
        picked = [subs[int(i)] for i in np.unique(pick.astype(int))]
        desc = self.embed([str(s.path) for s in picked])
        xy = np.array([(s.northing, s.easting) for s in picked])
        point["train_recall@1"] = cross_run_recall(desc, tuple(s.run for s in picked), xy)[
            "recall@1"
        ]
        result = evaluate(
            tr.eval_sets,
            lambda ss: self.embed([str(s.path) for s in ss]),
            name=self.cfg.variant,
            batch_size=64,
            progress=False,
        )
        point["eval_ar@1"] = result.ar1
        gap = self.attention_gap()
        if gap is not None:
            point["attention_stable_minus_unstable"] = round(gap, 4)
        if self.real is not None:
            rd = self.embed([f"real:{i}" for i in range(len(self.real.clouds))])
            r = cross_run_recall(rd, self.real.runs, self.real.xy)
            point["real_recall@1"], point["real_recall@5"] = r["recall@1"], r["recall@5"]
            point["real_recall@1_by_offset"] = {k: v["recall@1"] for k, v in r["by_offset"].items()}
        point["seconds"] = round(time.perf_counter() - t0, 1)
        with open(self.out / "curve.jsonl", "a") as f:
            f.write(json.dumps(point) + "\n")
        logger.info("curve %s", point)
        return point

    def train_step(self, indices: list[int]) -> float:
        """One Adam step of the head on a place-major in-batch set -> loss."""
        tr = self.trainer
        assert tr.ts is not None
        self._set_attention_bn(True)
        try:
            desc, att = self.descriptors_of([str(tr.ts.submaps[i].path) for i in indices])
        finally:
            self._set_attention_bn(False)
        loss = inbatch_loss(desc, self.cfg)
        if self.attention_labels:
            pairs = [self.attention_targets(tr.ts.submaps[i], att.shape[1]) for i in indices]
            target = torch.stack([t for t, _ in pairs]).to(att.device)
            mask = torch.stack([m for _, m in pairs]).to(att.device)
            if mask.any():
                p = att[mask].clamp(1e-6, 1.0 - 1e-6)
                loss = loss + self.attention_labels * F.binary_cross_entropy(p, target[mask])
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        return float(loss.detach())

    def mined_places(self, order: NDArray[np.int64], start: int) -> list[int]:
        """In-batch places by descriptor: the epoch's next place, then the training places whose
        current descriptors are nearest to it (place_spacing_m apart), each with its views."""
        tr = self.trainer
        assert tr.ts is not None and self.descriptors is not None
        first = int(order[start % len(order)])
        q = tr.queries
        d = np.linalg.norm(self.descriptors[q] - self.descriptors[first], axis=1)
        ranked = q[np.argsort(d, kind="stable")]
        return tr.sample_places(np.concatenate([[first], ranked[ranked != first]]), 0)

    def refresh(self) -> None:
        """Descriptors of every training submap with the current head (for mining)."""
        tr = self.trainer
        assert tr.ts is not None
        self.descriptors = self.embed([str(s.path) for s in tr.ts.submaps])

    def run(self, steps: int, curve_every: int, mine_every: int = 0) -> list[dict[str, Any]]:
        """Train ``steps`` steps; a curve point before the first and every ``curve_every``;
        with ``mine_every`` > 0 the places are mined by descriptor, refreshed that often."""
        if mine_every and self.cfg.place_near_m:
            raise ValueError("mining by descriptor replaces place_near_m: set it to 0")
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "curve.jsonl").unlink(missing_ok=True)
        self.build_bank()
        points = [self.curve_point(None)]
        tr = self.trainer
        per_epoch = len(tr.queries) // self.cfg.places_per_step
        window: list[float] = []
        t0 = time.perf_counter()
        while self.step < steps:
            epoch, k = divmod(self.step, per_epoch)
            order = tr.epoch_order(epoch)
            start = k * self.cfg.places_per_step
            if mine_every:
                if self.step % mine_every == 0:
                    self.refresh()
                indices = self.mined_places(order, start)
            else:
                indices = tr.sample_places(order, start)
            window.append(self.train_step(indices))
            self.step += 1
            if self.step == steps and self.attention_bn == "batch":
                self.recalibrate_attention_bn()
            if curve_every and self.step % curve_every == 0 or self.step == steps:
                logger.info(
                    "step %d: loss %.4f, %.1f steps/s",
                    self.step,
                    float(np.mean(window)),
                    self.step / (time.perf_counter() - t0),
                )
                points.append(self.curve_point(float(np.mean(window))))
                window = []
        return points

    def save(self) -> Path:
        """OUT/head.pt: an ordinary checkpoint of the whole network (pcan export reads it)."""
        from model_export.network_embed import save_checkpoint
        from model_export.train import CHECKPOINT_FORMAT, git_sha

        self.out.mkdir(parents=True, exist_ok=True)
        path = self.out / "head.pt"
        save_checkpoint(
            path,
            self.model,
            self.trainer.net_cfg,
            format=CHECKPOINT_FORMAT,
            train_config=self.cfg.to_dict(),
            state={
                "global_step": self.step,
                "head_trainable": self.trainable,
                "head_init": None if self.init is None else str(self.init),
                "attention_labels": self.attention_labels,
                "attention_bn": self.attention_bn,
                "attention_targets": list(self.attention_target_values),
                "lr": [g["lr"] for g in self.optimizer.param_groups],
            },
            git_sha=git_sha(),
        )
        return path


def _key_value(text: str) -> tuple[str, Any]:
    """KEY=VALUE with VALUE as JSON, or as a plain string when it is not JSON."""
    key, sep, value = text.partition("=")
    if not sep:
        raise SystemExit(f"--set expects KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def main(argv: list[str] | None = None) -> None:
    """Command line: train the head, write OUT/curve.jsonl, OUT/head.pt, OUT/summary.json."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True, type=Path, help="a TrainConfig JSON (recipe)")
    ap.add_argument(
        "--steps",
        type=int,
        default=500,
        help="Adam steps; 0 saves the initial network (k-means centres) for comparisons",
    )
    ap.add_argument("--curve-every", type=int, default=50)
    ap.add_argument("--trainable", choices=TRAINABLE, default="vlad")
    ap.add_argument(
        "--mine-every",
        type=int,
        default=0,
        help="mine each step's places by descriptor, refreshing the descriptors every N steps",
    )
    ap.add_argument(
        "--attention-lr",
        type=float,
        help="Adam's rate for the attention branch with --trainable attention (default: lr)",
    )
    ap.add_argument(
        "--oracle-attention",
        type=float,
        nargs="+",
        metavar="W",
        help="do not train: score the held-out runs with attention taken from the labels "
        "(weight W on vehicles, pedestrians, vegetation) and write OUT/oracle_attention.json",
    )
    ap.add_argument(
        "--init", type=Path, help="start from this checkpoint of the same network (no k-means)"
    )
    ap.add_argument(
        "--attention-labels",
        type=float,
        default=0.0,
        metavar="L",
        help="with --trainable attention: add L x cross-entropy of the attention against the "
        "town's labels (1 stable, 0 unstable classes); supervised, 0 = off",
    )
    ap.add_argument(
        "--attention-targets",
        type=float,
        nargs=2,
        default=(1.0, 0.0),
        metavar=("STABLE", "UNSTABLE"),
        help="the --attention-labels targets (default 1 0)",
    )
    ap.add_argument(
        "--attention-bn",
        choices=("frozen", "batch"),
        default="frozen",
        help="with --trainable attention: the branch's BNs by batch statistics while training "
        "(re-estimated at the end) or frozen like the rest",
    )
    ap.add_argument("--bank", type=Path, help="feature-bank folder, shared by runs of one backbone")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="config overrides")
    args = ap.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    cfg = TrainConfig.load(args.config)
    if args.set:
        cfg = cfg.override(**dict(_key_value(kv) for kv in args.set))
    if args.steps < 0 or args.curve_every < 0 or args.mine_every < 0:
        ap.error("--steps, --curve-every and --mine-every must be >= 0")
    try:  # HeadTrainer checks the attention options' values and combinations
        ht = HeadTrainer(
            cfg,
            trainable=args.trainable,
            bank=args.bank,
            attention_lr=args.attention_lr,
            init=args.init,
            attention_labels=args.attention_labels,
            attention_bn=args.attention_bn,
            attention_targets=tuple(args.attention_targets),
        )
    except ValueError as e:
        ap.error(str(e))
    if args.oracle_attention:
        if any(not 0.0 <= w <= 1.0 for w in args.oracle_attention):
            ap.error("--oracle-attention weights must be within 0..1")
        ht.build_bank()
        rows = ht.oracle_attention(args.oracle_attention)
        ht.out.mkdir(parents=True, exist_ok=True)
        (ht.out / "oracle_attention.json").write_text(json.dumps(rows, indent=2) + "\n")
        print(json.dumps(rows, indent=2))
        return
    points = ht.run(args.steps, args.curve_every, args.mine_every)
    path = ht.save()
    summary: dict[str, Any] = {"first": points[0], "last": points[-1], "checkpoint": str(path)}
    if ht.real is not None and args.trainable == "last":
        # the curve's attention is the initial one; score the real submaps through the network
        from model_export.network_embed import embed_clouds
        from model_export.real_eval import evaluate_real

        r = evaluate_real(lambda c: embed_clouds(ht.model, c)[0], ht.real)
        summary["real_full_network"] = {"recall@1": r["recall@1"], "recall@5": r["recall@5"]}
    (ht.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
