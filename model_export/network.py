"""PCAN (Zhang & Xiao, CVPR 2019) and its baselines in PyTorch, fed the ONNX contract inputs.

Every variant takes the contract inputs of ARCHITECTURE.md in its positional order and returns
``(descriptor (B, D_out) L2-normalised, attention (B, N))``; the grouping (FPS, ball query, 3-NN)
comes from ``service.pointcloud.grouping`` as inputs, so nothing here samples or sorts.

Variants (``NetworkConfig.variant``):

- ``pcan``: PointNet backbone -> contextual attention (MSG + group-all + 2 FP) -> attention-weighted
  NetVLAD, as in PCAN.md.
- ``pointnetvlad``: the same without attention (attention output = ones).
- ``pn_max``: backbone, max over points of the 1024-d ReLU features (PointNet's global feature,
  before the per-point L2 normalisation that only feeds NetVLAD), FC 1024 -> 256 with bias, L2.
- ``pan``: attention from per-point features only: the FP2 layer without its interpolated context,
  i.e. MLP [128, 128] on concat(xyz 3, F 1024) and the same head; no sampling or grouping.

Layers follow the released TensorFlow code (tf_util / pointnet_util / loupe). Two choices that
keep the function but not the TF variable list:

- a conv/fc followed by BN has no bias here (TF adds one; BN's mean subtraction cancels it exactly
  and in train mode its gradient is only rounding noise);
- a T-Net's last layer holds the identity in its bias (TF adds a constant eye to a zero bias).
"""

from __future__ import annotations

import contextlib
import math
from typing import TYPE_CHECKING, Any, Literal

import torch
import torch.nn.functional as F
from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, PositiveInt, model_validator
from torch import Tensor, nn
from torch.nn.utils import skip_init

if TYPE_CHECKING:
    from service.pointcloud.grouping import GroupingParams

VARIANTS: tuple[str, ...] = ("pcan", "pointnetvlad", "pn_max", "pan")
ATTENTION_VARIANTS: tuple[str, ...] = ("pcan", "pan")

# Fixed widths of the PointNet backbone (PointNetVLAD's released code).
TNET_POINT_WIDTHS: tuple[int, ...] = (64, 128, 1024)
TNET_FC_WIDTHS: tuple[int, ...] = (512, 256)
BACKBONE_MLP1: tuple[int, ...] = (64, 64)
BACKBONE_MLP2_HIDDEN: tuple[int, ...] = (64, 128)  # followed by feature_dim

# BN decay schedule of the released code (TF decay = 1 - PyTorch momentum).
BN_MOMENTUM_INIT = 0.5
BN_MOMENTUM_RATE = 0.5
BN_MOMENTUM_STEP = 200_000  # samples
BN_MOMENTUM_FLOOR = 0.01  # TF decay clipped at 0.99


class NetworkConfig(BaseModel):
    """Hyper-parameters of the network; defaults are the released PCAN code. Frozen; unknown
    keys are refused and every bound is declared."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    variant: Literal["pcan", "pointnetvlad", "pn_max", "pan"] = "pcan"
    # contract N; the network itself runs for any N >= num_centroids
    num_points: int = Field(4096, ge=1)
    num_centroids: int = Field(256, ge=1)  # S
    feature_dim: int = Field(1024, ge=1)  # D of the per-point features / NetVLAD
    clusters: int = Field(64, ge=1)
    output_dim: int = Field(256, ge=1)
    radii: tuple[PositiveFloat, ...] = (0.1, 0.2, 0.4)  # used by the grouping, recorded here
    samples: tuple[PositiveInt, ...] = (16, 32, 64)  # K per radius
    msg_mlps: tuple[tuple[PositiveInt, ...], ...] = ((16, 16, 32), (32, 32, 64), (32, 64, 64))
    global_mlp: tuple[PositiveInt, ...] = (256, 512)
    fp1_mlp: tuple[PositiveInt, ...] = (256, 128)
    fp2_mlp: tuple[PositiveInt, ...] = (128, 128)
    dropout: float = Field(0.5, ge=0.0, lt=1.0)
    bn_eps: float = Field(1e-3, gt=0.0)  # TF default
    bn_momentum: float = Field(BN_MOMENTUM_INIT, gt=0.0, le=1.0)  # PyTorch convention: 1 - TF decay
    vlad_bn_momentum: float = Field(0.001, gt=0.0, le=1.0)  # NetVLAD BNs: TF decay 0.999
    gating: bool = True
    # Apply each first linear layer before its gather / interpolation (exact, much less copying).
    pregather: bool = True

    @model_validator(mode="after")
    def _contract(self) -> NetworkConfig:
        if len(self.radii) != 3 or len(self.samples) != 3 or len(self.msg_mlps) != 3:
            raise ValueError("the ONNX contract has exactly three MSG scales")
        if self.num_points < self.num_centroids:
            raise ValueError("num_points must be >= num_centroids")
        return self

    @property
    def has_attention(self) -> bool:
        """Whether the variant computes an attention map."""
        return self.variant in ATTENTION_VARIANTS

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (tuples become lists)."""
        return json_ready(self.model_dump())

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> NetworkConfig:
        """Inverse of to_dict; unknown keys are an error that names the known ones."""
        unknown = sorted(set(d) - set(cls.model_fields))
        if unknown:
            raise ValueError(
                f"unknown NetworkConfig keys {unknown}; known: {sorted(cls.model_fields)}"
            )
        return cls.model_validate(d)

    def replace(self, **changes: Any) -> NetworkConfig:
        """A validated copy with ``changes``."""
        return self.from_dict({**self.model_dump(), **changes})

    def grouping_params(self) -> GroupingParams:
        """The grouping parameters that produce this network's inputs."""
        from service.pointcloud.grouping import GroupingParams

        return GroupingParams(
            num_centroids=self.num_centroids, radii=self.radii, samples=self.samples
        )


def json_ready(v: Any) -> Any:
    """Tuples -> lists, recursively."""
    if isinstance(v, dict):
        return {k: json_ready(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_ready(x) for x in v]
    return v


# --- building blocks ------------------------------------------------------------------------------
class VladBatchNorm(nn.BatchNorm1d):
    """A NetVLAD BN: fixed momentum (TF decay 0.999), left alone by set_bn_momentum."""


def _bn_last(bn: nn.BatchNorm1d, x: Tensor) -> Tensor:
    """BN over the last dim of (..., C): statistics over every leading position."""
    shape = x.shape
    return bn(x.reshape(-1, shape[-1])).reshape(shape)


class Dense(nn.Module):
    """tf_util conv 1x1 / fc with BN: linear (no bias) + BN + ReLU on the last dim of (..., C)."""

    def __init__(self, cin: int, cout: int, cfg: NetworkConfig) -> None:
        super().__init__()
        self.linear = nn.Linear(cin, cout, bias=False)
        self.bn = nn.BatchNorm1d(cout, eps=cfg.bn_eps, momentum=cfg.bn_momentum)
        nn.init.xavier_uniform_(self.linear.weight)  # tf_util default

    def activate(self, y: Tensor) -> Tensor:
        """BN + ReLU of an already linear-transformed (..., C)."""
        return F.relu(_bn_last(self.bn, y))

    def forward(self, x: Tensor) -> Tensor:
        """(..., cin) -> (..., cout)."""
        return self.activate(self.linear(x))


def mlp(cin: int, widths: tuple[int, ...], cfg: NetworkConfig) -> nn.Sequential:
    """A chain of Dense layers cin -> widths[0] -> ... -> widths[-1]."""
    chans = (cin, *widths)
    return nn.Sequential(*(Dense(a, b, cfg) for a, b in zip(chans[:-1], chans[1:], strict=True)))


def _gather(values: Tensor, idx: Tensor) -> Tensor:
    """values (B, M, C) gathered at idx (B, ...) into M -> (B, ..., C); one flat index_select."""
    B, M, C = values.shape
    offset = (torch.arange(B, device=idx.device, dtype=idx.dtype) * M).view(
        B, *([1] * (idx.dim() - 1))
    )
    flat = torch.index_select(values.reshape(B * M, C), 0, (idx + offset).reshape(-1))
    return flat.view(*idx.shape, C)


# --- backbone -------------------------------------------------------------------------------------
class TNet(nn.Module):
    """PointNet transform net: (B, N, k) -> (B, k, k), identity at initialisation."""

    def __init__(self, k: int, cfg: NetworkConfig) -> None:
        super().__init__()
        self.k = k
        self.point_mlp = mlp(k, TNET_POINT_WIDTHS, cfg)
        self.fc = mlp(TNET_POINT_WIDTHS[-1], TNET_FC_WIDTHS, cfg)
        self.transform = nn.Linear(TNET_FC_WIDTHS[-1], k * k)
        nn.init.zeros_(self.transform.weight)
        with torch.no_grad():
            self.transform.bias.copy_(torch.eye(k).flatten())

    def forward(self, x: Tensor) -> Tensor:
        """(B, N, k) -> (B, k, k)."""
        g = self.point_mlp(x).amax(dim=1)
        return self.transform(self.fc(g)).view(-1, self.k, self.k)


class Backbone(nn.Module):
    """PointNetVLAD backbone: both T-Nets, shared MLPs, no pooling -> (B, N, D) ReLU features."""

    def __init__(self, cfg: NetworkConfig) -> None:
        super().__init__()
        self.input_tnet = TNet(3, cfg)
        self.mlp1 = mlp(3, BACKBONE_MLP1, cfg)
        self.feature_tnet = TNet(BACKBONE_MLP1[-1], cfg)
        self.mlp2 = mlp(BACKBONE_MLP1[-1], (*BACKBONE_MLP2_HIDDEN, cfg.feature_dim), cfg)

    def forward(self, points: Tensor) -> Tensor:
        """(B, N, 3) -> (B, N, D), before the per-point L2 normalisation."""
        x = torch.bmm(points, self.input_tnet(points))
        f = self.mlp1(x)
        f = torch.bmm(f, self.feature_tnet(f))
        return self.mlp2(f)


# --- attention ------------------------------------------------------------------------------------
class AttentionHead(nn.Module):
    """conv 1x1 C -> 1 + BN + ReLU, dropout (train only), conv 1 -> 1 with bias, sigmoid."""

    def __init__(self, cin: int, cfg: NetworkConfig) -> None:
        super().__init__()
        self.hidden = Dense(cin, 1, cfg)
        self.dropout = nn.Dropout(cfg.dropout)
        self.out = nn.Linear(1, 1)
        nn.init.xavier_uniform_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, x: Tensor) -> Tensor:
        """(B, N, C) -> (B, N) in (0, 1)."""
        return torch.sigmoid(self.out(self.dropout(self.hidden(x)))).squeeze(-1)


class ContextAttention(nn.Module):
    """PCAN's attention branch: MSG set abstraction, group-all, FP 1 -> S, FP S -> N, head."""

    def __init__(self, cfg: NetworkConfig) -> None:
        super().__init__()
        D = cfg.feature_dim
        self.feature_dim = D
        self.pregather = cfg.pregather
        # per scale input: concat(features D, centred xyz 3), features first (pointnet_util)
        self.msg = nn.ModuleList(mlp(D + 3, m, cfg) for m in cfg.msg_mlps)
        c1 = sum(m[-1] for m in cfg.msg_mlps)  # 160
        # group-all: concat(xyz 3, features), xyz first, one "centroid" at the origin
        self.global_mlp = mlp(3 + c1, cfg.global_mlp, cfg)
        # FP: concat(interpolated, skip); skip of FP2 = concat(xyz 3, F D)
        self.fp1 = mlp(cfg.global_mlp[-1] + c1, cfg.fp1_mlp, cfg)
        self.fp2 = mlp(cfg.fp1_mlp[-1] + 3 + D, cfg.fp2_mlp, cfg)
        self.head = AttentionHead(cfg.fp2_mlp[-1], cfg)

    def forward(
        self,
        xyz: Tensor,
        feats: Tensor,
        centroid_idx: Tensor,
        group_idx: tuple[Tensor, ...],
        interp_idx: Tensor,
        interp_weight: Tensor,
    ) -> Tensor:
        """Raw xyz (B, N, 3), F (B, N, D), contract indices -> attention (B, N)."""
        D = self.feature_dim
        B = xyz.shape[0]
        centroid_xyz = _gather(xyz, centroid_idx)  # (B, S, 3)
        S = centroid_xyz.shape[1]
        fp2_first = self.fp2[0]
        if self.pregather:
            # W [f, x - c] = (W_f f + W_x x) - W_x c: one GEMM over all N points for the three
            # scales and FP2's feature part, then gather only the few projected channels.
            w_msg = [scale[0].linear.weight for scale in self.msg]  # (c_i, D + 3)
            widths = [w.shape[0] for w in w_msg]
            c_fp = fp2_first.linear.weight.shape[0]
            c1_in = fp2_first.linear.weight.shape[1] - 3 - D  # interpolated channels
            w_fp_i, w_fp_x, w_fp_f = fp2_first.linear.weight.split((c1_in, 3, D), dim=1)
            w_f = torch.cat([w[:, :D] for w in w_msg] + [w_fp_f])
            w_x = torch.cat([w[:, D:] for w in w_msg] + [w_fp_x])
            proj = feats @ w_f.T + xyz @ w_x.T  # (B, N, sum c_i + c_fp)
            cproj = centroid_xyz @ w_x[: sum(widths)].T  # (B, S, sum c_i)
            parts = proj.split((*widths, c_fp), dim=-1)
            cparts = cproj.split(widths, dim=-1)
            pooled = []
            for scale, idx, p, cp in zip(self.msg, group_idx, parts[:-1], cparts, strict=True):
                g = _gather(p.contiguous(), idx) - cp.unsqueeze(2)  # (B, S, K, c)
                pooled.append(scale[1:](scale[0].activate(g)).amax(dim=2))
        else:
            pooled = []
            for scale, idx in zip(self.msg, group_idx, strict=True):
                gx = _gather(xyz, idx) - centroid_xyz.unsqueeze(2)  # (B, S, K, 3)
                g = torch.cat([_gather(feats, idx), gx], dim=-1)  # (B, S, K, D + 3)
                pooled.append(scale(g).amax(dim=2))
        l1 = torch.cat(pooled, dim=-1)  # (B, S, 160)

        # group-all SA and FP 1 -> S: interpolation from a single point is a broadcast
        g = self.global_mlp(torch.cat([centroid_xyz, l1], dim=-1)).amax(dim=1)  # (B, 512)
        l1 = self.fp1(torch.cat([g.unsqueeze(1).expand(B, S, g.shape[-1]), l1], dim=-1))

        # FP S -> N by the given 3-NN weights, skip = concat(xyz, F)
        w = interp_weight.unsqueeze(-1)  # (B, N, 3, 1)
        if self.pregather:
            # interpolation is linear, so project the S centroids first
            interp = (_gather(l1 @ w_fp_i.T, interp_idx) * w).sum(dim=2)
            h = fp2_first.activate(interp + parts[-1])
        else:
            interp = (_gather(l1, interp_idx) * w).sum(dim=2)  # (B, N, 128)
            h = fp2_first(torch.cat([interp, xyz, feats], dim=-1))
        return self.head(self.fp2[1:](h))


class PointAttention(nn.Module):
    """PAN ablation: FP2's MLP on concat(xyz, F) without interpolated context, same head."""

    def __init__(self, cfg: NetworkConfig) -> None:
        super().__init__()
        self.point_mlp = mlp(3 + cfg.feature_dim, cfg.fp2_mlp, cfg)
        self.head = AttentionHead(cfg.fp2_mlp[-1], cfg)

    def forward(self, xyz: Tensor, feats: Tensor) -> Tensor:
        """Raw xyz (B, N, 3), F (B, N, D) -> attention (B, N)."""
        return self.head(self.point_mlp(torch.cat([xyz, feats], dim=-1)))


# --- aggregation ----------------------------------------------------------------------------------
class NetVLAD(nn.Module):
    """loupe NetVLAD with BN'd soft assignment, optional per-point weights, FC, context gating."""

    def __init__(self, cfg: NetworkConfig) -> None:
        super().__init__()
        D, K, out = cfg.feature_dim, cfg.clusters, cfg.output_dim
        mom, eps = cfg.vlad_bn_momentum, cfg.bn_eps
        self.cluster_weights = nn.Parameter(torch.randn(D, K) / math.sqrt(D))
        self.cluster_bn = VladBatchNorm(K, eps=eps, momentum=mom)
        self.centers = nn.Parameter(torch.randn(K, D) / math.sqrt(D))  # TF cluster_weights2
        # skip_init: the default init of 16.8 M weights would be drawn only to be overwritten
        self.hidden = skip_init(nn.Linear, K * D, out, bias=False)
        nn.init.normal_(self.hidden.weight, std=1 / math.sqrt(K))  # loupe's init
        self.bn = VladBatchNorm(out, eps=eps, momentum=mom)
        self.gating = cfg.gating
        if cfg.gating:
            self.gating_weights = nn.Linear(out, out, bias=False)
            nn.init.normal_(self.gating_weights.weight, std=1 / math.sqrt(out))
            self.gating_bn = VladBatchNorm(out, eps=eps, momentum=mom)

    def forward(self, feats: Tensor, weight: Tensor | None = None) -> Tensor:
        """F (B, N, D) unit rows, weight (B, N) or None -> (B, out), not yet L2-normalised."""
        B = feats.shape[0]
        a = torch.softmax(_bn_last(self.cluster_bn, feats @ self.cluster_weights), dim=-1)
        if weight is not None:
            a = a * weight.unsqueeze(-1)  # PCAN: each point's assignment row scaled by m
        vlad = torch.bmm(a.transpose(1, 2), feats) - a.sum(dim=1).unsqueeze(-1) * self.centers
        vlad = F.normalize(vlad, dim=2)  # intra-normalisation over D
        # flatten (D, K) as loupe does, so index = d * K + k
        vlad = F.normalize(vlad.transpose(1, 2).reshape(B, -1), dim=1)
        x = self.bn(self.hidden(vlad))
        if self.gating:
            x = x * torch.sigmoid(self.gating_bn(self.gating_weights(x)))
        return x


# --- the network ----------------------------------------------------------------------------------
class PlaceRecognitionNet(nn.Module):
    """PCAN or one of its baselines behind the ONNX contract's inputs and outputs."""

    def __init__(self, cfg: NetworkConfig) -> None:
        super().__init__()
        self.config = cfg
        self.backbone = Backbone(cfg)
        self.attention: nn.Module | None = None
        if cfg.variant == "pcan":
            self.attention = ContextAttention(cfg)
        elif cfg.variant == "pan":
            self.attention = PointAttention(cfg)
        if cfg.variant == "pn_max":
            self.pool_fc = nn.Linear(cfg.feature_dim, cfg.output_dim)
            nn.init.xavier_uniform_(self.pool_fc.weight)
            nn.init.zeros_(self.pool_fc.bias)
        else:
            self.vlad = NetVLAD(cfg)

    def forward(
        self,
        points: Tensor,
        centroid_idx: Tensor,
        group_idx_r1: Tensor,
        group_idx_r2: Tensor,
        group_idx_r3: Tensor,
        interp_idx: Tensor,
        interp_weight: Tensor,
    ) -> tuple[Tensor, Tensor]:
        """Contract inputs (points (B, N, 3), indices) -> descriptor (B, 256), attention (B, N)."""
        raw = self.backbone(points)  # (B, N, D)
        # Under a training autocast (TrainConfig.precision "bf16") only the backbone runs in
        # bfloat16: NetVLAD's residuals x - c cancel, and their gradients in bfloat16 point
        # elsewhere (cosine 0.18 for the centres, 0.98 for the first layers; LEARNING 14).
        if raw.dtype != torch.float32:
            raw = raw.float()
        with _full_precision(points):
            if self.config.variant == "pn_max":
                desc = self.pool_fc(raw.amax(dim=1))
                return F.normalize(desc, dim=1), torch.ones_like(points[..., 0])

            feats = F.normalize(raw, dim=-1)  # F: per-point L2 normalisation (released code)
            if self.config.variant == "pcan":
                groups = (group_idx_r1, group_idx_r2, group_idx_r3)
                att = self.attention(points, feats, centroid_idx, groups, interp_idx, interp_weight)
            elif self.config.variant == "pan":
                att = self.attention(points, feats)
            else:
                att = None
            desc = F.normalize(self.vlad(feats, att), dim=1)
            return desc, (torch.ones_like(points[..., 0]) if att is None else att)


def _full_precision(like: Tensor) -> Any:
    """A context that turns off an enclosing autocast on ``like``'s device (else a no-op)."""
    device = like.device.type
    if torch.is_autocast_enabled(device):
        return torch.autocast(device, enabled=False)
    return contextlib.nullcontext()


def build_network(config: NetworkConfig | None = None) -> PlaceRecognitionNet:
    """A freshly initialised network for config (default: PCAN)."""
    return PlaceRecognitionNet(config or NetworkConfig())


# --- parameters and BN ----------------------------------------------------------------------------
def count_parameters(model: nn.Module) -> int:
    """Number of parameters (BN running statistics are buffers, not counted)."""
    return sum(p.numel() for p in model.parameters())


def expected_parameter_count(config: NetworkConfig) -> int:
    """Parameter count implied by the layer table of PCAN.md (independent of the modules)."""

    def dense(cin: int, cout: int) -> int:
        return cin * cout + 2 * cout  # weight + BN gamma/beta

    def chain(cin: int, widths: tuple[int, ...]) -> int:
        chans = (cin, *widths)
        return sum(dense(a, b) for a, b in zip(chans[:-1], chans[1:], strict=True))

    def tnet(k: int) -> int:
        return (
            chain(k, TNET_POINT_WIDTHS)
            + chain(TNET_POINT_WIDTHS[-1], TNET_FC_WIDTHS)
            + TNET_FC_WIDTHS[-1] * k * k
            + k * k
        )

    D, K, out = config.feature_dim, config.clusters, config.output_dim
    total = (
        tnet(3)
        + chain(3, BACKBONE_MLP1)
        + tnet(BACKBONE_MLP1[-1])
        + chain(BACKBONE_MLP1[-1], (*BACKBONE_MLP2_HIDDEN, D))
    )
    head = dense(config.fp2_mlp[-1], 1) + 1 + 1  # conv 128->1 + BN, conv 1->1 with bias
    if config.variant == "pn_max":
        return total + D * out + out
    total += D * K + 2 * K + K * D + K * D * out + 2 * out  # assignment + BN, centres, FC + BN
    if config.gating:
        total += out * out + 2 * out
    if config.variant == "pcan":
        c1 = sum(m[-1] for m in config.msg_mlps)
        total += sum(chain(D + 3, m) for m in config.msg_mlps)
        total += chain(3 + c1, config.global_mlp)
        total += chain(config.global_mlp[-1] + c1, config.fp1_mlp)
        total += chain(config.fp1_mlp[-1] + 3 + D, config.fp2_mlp) + head
    elif config.variant == "pan":
        total += chain(3 + D, config.fp2_mlp) + head
    return total


def set_bn_momentum(model: nn.Module, momentum: float) -> int:
    """Set the momentum of every scheduled BN (not NetVLAD's); returns how many were set."""
    n = 0
    for m in model.modules():
        if isinstance(m, nn.modules.batchnorm._BatchNorm) and not isinstance(m, VladBatchNorm):
            m.momentum = momentum
            n += 1
    return n


def bn_momentum_at(samples_seen: int) -> float:
    """Released-code BN schedule: momentum 0.5 halved every 200k samples, floor 0.01."""
    k = samples_seen // BN_MOMENTUM_STEP
    return max(BN_MOMENTUM_FLOOR, BN_MOMENTUM_INIT * BN_MOMENTUM_RATE**k)
