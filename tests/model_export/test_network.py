"""Tests of the PCAN network and its baselines (model_export/network.py, network_embed.py)."""

from __future__ import annotations

import copy
import json
import time

import numpy as np
import pytest
import torch

from model_export.loss import lazy_quadruplet_loss
from model_export.network import (
    VARIANTS,
    NetworkConfig,
    bn_momentum_at,
    build_network,
    count_parameters,
    expected_parameter_count,
    set_bn_momentum,
)
from model_export.network_embed import (
    checkpoint_embed,
    embed_clouds,
    grouped_inputs,
    load_checkpoint,
    save_checkpoint,
)
from service.pointcloud.grouping import group_batch

torch.set_num_threads(2)

SMALL = NetworkConfig(num_points=256, num_centroids=32)


def make_cloud(rng: np.random.Generator, n: int, place: np.ndarray | None = None) -> np.ndarray:
    """A cloud (n, 3) float32 of gaussian blobs, normalised like a benchmark submap."""
    blobs = rng.uniform(-1, 1, (10, 4)) if place is None else place
    which = rng.integers(0, len(blobs), n)
    scale = 0.03 + 0.12 * np.abs(blobs[which, 3:4])
    p = blobs[which, :3] + rng.normal(size=(n, 3)) * scale
    p -= p.mean(axis=0)
    p *= 0.5 / np.linalg.norm(p, axis=1).mean()
    return np.clip(p, -1, 1).astype(np.float32)


def clouds(seed: int, b: int, n: int) -> np.ndarray:
    """A batch (b, n, 3) of unrelated clouds."""
    rng = np.random.default_rng(seed)
    return np.stack([make_cloud(rng, n) for _ in range(b)])


def with_bn_stats(model: torch.nn.Module, inputs: tuple[torch.Tensor, ...]) -> None:
    """Give every BN the statistics of one train-mode batch (momentum 1), then eval mode."""
    set_bn_momentum(model, 1.0)
    model.train()
    with torch.no_grad():
        model(*inputs)
    model.eval()


@pytest.fixture(scope="module")
def small_inputs() -> tuple[torch.Tensor, ...]:
    """Contract inputs of 8 small clouds (N=256, S=32)."""
    return grouped_inputs(clouds(0, 8, 256), SMALL)


@pytest.fixture(scope="module")
def small_models(small_inputs) -> dict[str, torch.nn.Module]:
    """One SMALL model per variant with BN statistics, in eval mode; deepcopy before mutating."""
    out = {}
    for variant in VARIANTS:
        torch.manual_seed(0)
        out[variant] = build_network(SMALL.replace(variant=variant))
        with_bn_stats(out[variant], small_inputs)
    return out


@pytest.mark.parametrize("variant", VARIANTS)
def test_shapes_norms_attention_and_batch_independence(variant, small_inputs, small_models):
    model = small_models[variant]
    with torch.no_grad():
        desc, att = model(*small_inputs)
        assert desc.shape == (8, 256) and att.shape == (8, 256)
        assert desc.dtype == att.dtype == torch.float32
        torch.testing.assert_close(desc.norm(dim=1), torch.ones(8))
        if variant in ("pcan", "pan"):
            assert ((att > 0) & (att < 1)).all()
            # with real BN statistics the head's ReLU is alive for part of the points
            assert (att.std(dim=1) > 1e-3).all(), att.std(dim=1)
        else:
            assert (att == 1).all()
        # eval-mode BN: a cloud's outputs do not depend on the rest of the batch
        for i in (0, 5):
            desc1, att1 = model(*(t[i : i + 1] for t in small_inputs))
            torch.testing.assert_close(desc1[0], desc[i], atol=1e-5, rtol=0)
            torch.testing.assert_close(att1[0], att[i], atol=1e-5, rtol=0)


def test_random_init_attention_is_nearly_constant(small_inputs):
    # NOTES.md: fresh BN statistics (mean 0, var 1) leave the head's ReLU dead for most points
    model = build_network(SMALL).eval()
    with torch.no_grad():
        _, att = model(*small_inputs)
    dead = (att == 0.5).float().mean().item()  # sigmoid(bias 0) where the ReLU is dead
    print(f"random init: attention std {att.std().item():.2e}, dead-ReLU share {dead:.3f}")
    assert dead > 0.5


@pytest.mark.parametrize("variant", VARIANTS)
def test_gradients_reach_every_parameter(variant, small_inputs, small_models):
    torch.manual_seed(0)
    model = copy.deepcopy(small_models[variant]).train()
    # The T-Nets' last layers start at zero weight (identity transform), which blocks every
    # gradient into the T-Net below them; nudge them as one optimiser step would.
    with torch.no_grad():
        for tnet in (model.backbone.input_tnet, model.backbone.feature_tnet):
            tnet.transform.weight.normal_(0, 1e-3)
    inputs = tuple(t[:3] for t in small_inputs)  # train-mode BN on (B, C) needs B > 1
    desc, att = model(*inputs)
    g = torch.Generator().manual_seed(1)
    loss = (desc * torch.randn(desc.shape, generator=g)).sum()
    loss = loss + (att * torch.randn(att.shape, generator=g)).sum()
    loss.backward()
    missing = [n for n, p in model.named_parameters() if p.grad is None]
    zero = [n for n, p in model.named_parameters() if p.grad is not None and not p.grad.any()]
    assert not missing and not zero, (missing, zero)


@pytest.mark.parametrize("variant", VARIANTS)
def test_parameter_count_matches_layer_table(variant):
    config = NetworkConfig(variant=variant)
    actual = count_parameters(build_network(config))
    expected = expected_parameter_count(config)
    print(f"{variant}: {actual:,} parameters (layer table {expected:,})")
    assert actual == expected
    if variant == "pointnetvlad":
        assert actual == 19_781_769  # 19.78 M, as reported for PointNetVLAD


def test_pregather_equals_naive_order(small_inputs, small_models):
    fast = copy.deepcopy(small_models["pcan"])
    naive = copy.deepcopy(fast)
    naive.attention.pregather = False
    with torch.no_grad():
        for a, b in zip(fast(*small_inputs), naive(*small_inputs), strict=True):
            torch.testing.assert_close(a, b, atol=2e-5, rtol=1e-4)
    # train mode too (batch statistics of the gathered tensors), without dropout's randomness
    for m in (fast, naive):
        m.attention.head.dropout.p = 0.0
        m.train()
    inputs = tuple(t[:4] for t in small_inputs)
    for a, b in zip(fast(*inputs), naive(*inputs), strict=True):
        torch.testing.assert_close(a, b, atol=2e-5, rtol=1e-4)


def test_config_round_trip():
    config = NetworkConfig(variant="pan", num_centroids=128, samples=(8, 16, 32))
    d = json.loads(json.dumps(config.to_dict()))
    assert NetworkConfig.from_dict(d) == config
    with pytest.raises(ValueError, match="unknown"):
        NetworkConfig.from_dict({**d, "bogus": 1})
    with pytest.raises(ValueError, match="variant"):
        NetworkConfig(variant="pointnet")
    assert config.grouping_params().samples == (8, 16, 32)


def test_bn_momentum_setter_and_schedule():
    model = build_network(SMALL)
    n = set_bn_momentum(model, 0.25)
    vlad = {id(m) for m in model.vlad.modules()}
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            assert m.eps == 1e-3
            assert m.momentum == (0.001 if id(m) in vlad else 0.25)
    assert n == sum(isinstance(m, torch.nn.BatchNorm1d) for m in model.modules()) - 3
    assert [bn_momentum_at(s) for s in (0, 199_999, 200_000, 400_000, 10**7)] == [
        0.5,
        0.5,
        0.25,
        0.125,
        0.01,
    ]


def test_rotation_about_z_keeps_grouping_indices():
    cloud = clouds(3, 1, 4096)[0]

    def rotated(theta: float) -> np.ndarray:
        c, s = np.cos(theta), np.sin(theta)
        r = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        return (cloud.astype(np.float64) @ r.T).astype(np.float32)

    keys = ("centroid_idx", "group_idx_r1", "group_idx_r2", "group_idx_r3", "interp_idx")
    ref = group_batch(cloud[None])
    # 90 degrees permutes |dx|, |dy| exactly: bit-identical squared distances and indices
    quarter = np.stack([-cloud[:, 1], cloud[:, 0], cloud[:, 2]], axis=1)
    got = group_batch(quarter[None])
    for k in keys:
        np.testing.assert_array_equal(got[k], ref[k])
    np.testing.assert_array_equal(got["interp_weight"], ref["interp_weight"])
    # arbitrary angles: rounding moves a few distances across ties / radii
    for theta in (0.3, -1.2):
        got = group_batch(rotated(theta)[None])
        same = {k: float((got[k] == ref[k]).mean()) for k in keys}
        print(f"rotation {theta:+.1f} rad: share of identical indices {same}")
        assert min(same.values()) > 0.99, same


def test_rotated_points_with_cached_grouping_run(small_inputs, small_models):
    # training augmentation rotates a cloud and reuses its cached grouping
    model = small_models["pcan"]
    theta = 0.7
    r = torch.tensor(
        [[np.cos(theta), -np.sin(theta), 0], [np.sin(theta), np.cos(theta), 0], [0, 0, 1]],
        dtype=torch.float32,
    )
    inputs = (small_inputs[0] @ r.T, *small_inputs[1:])
    with torch.no_grad():
        desc, att = model(*inputs)
    assert torch.isfinite(desc).all() and torch.isfinite(att).all()
    torch.testing.assert_close(desc.norm(dim=1), torch.ones(8))


def test_tiny_overfit_with_lazy_quadruplet_loss():
    # 8 unrelated clouds paired arbitrarily into 4 "places": the loss can only fall by fitting.
    # Per query: 1 positive, the 2 clouds of 2 other places as negatives, the 4th place as the
    # "other negative". Narrow features/clusters keep it fast; the code path is the full PCAN.
    torch.manual_seed(0)
    config = NetworkConfig(num_points=128, num_centroids=16, feature_dim=128, clusters=16)
    inputs = grouped_inputs(clouds(7, 8, 128), config)
    model = build_network(config).train()
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    q = torch.tensor([0, 2, 4, 6])
    pos = (q + 1).unsqueeze(1)
    neg = torch.tensor([[2, 3, 4, 5], [4, 5, 6, 7], [6, 7, 0, 1], [0, 1, 2, 3]])
    other = torch.tensor([6, 0, 2, 4])
    losses = []
    for _ in range(8):
        desc, _ = model(*inputs)
        loss = lazy_quadruplet_loss(desc[q], desc[pos], desc[neg], desc[other])
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    print("overfit losses", " ".join(f"{x:.3f}" for x in losses))
    assert losses[0] > 0.3
    assert np.mean(losses[-3:]) < 0.3 * losses[0]


def test_full_size_shape_and_timing():
    inputs = grouped_inputs(clouds(5, 1, 4096), NetworkConfig())
    assert [tuple(t.shape) for t in inputs] == [
        (1, 4096, 3),
        (1, 256),
        (1, 256, 16),
        (1, 256, 32),
        (1, 256, 64),
        (1, 4096, 3),
        (1, 4096, 3),
    ]
    model = build_network().eval()
    with torch.inference_mode():
        model(*inputs)  # warm-up
        t0 = time.perf_counter()
        desc, att = model(*inputs)
        t_fwd = time.perf_counter() - t0
    assert desc.shape == (1, 256) and att.shape == (1, 4096)
    # forward + backward, BN frozen (train-mode BN over a batch of one cloud is undefined)
    t0 = time.perf_counter()
    desc, att = model(*inputs)
    (desc.sum() + att.sum()).backward()
    t_bwd = time.perf_counter() - t0
    print(
        f"N=4096 B=1 {torch.get_num_threads()} threads: forward {t_fwd * 1e3:.0f} ms, "
        f"forward+backward {t_bwd * 1e3:.0f} ms ({1 / t_bwd:.2f} clouds/s)"
    )


def test_checkpoint_round_trip_and_embed(tmp_path, small_models):
    model = small_models["pcan"]
    config = model.config
    path = tmp_path / "model.pt"
    save_checkpoint(path, model, config, epoch=3, note="test")
    loaded, cfg, extra = load_checkpoint(path)
    assert cfg == config and extra == {"epoch": 3, "note": "test"} and not loaded.training
    with pytest.raises(ValueError, match="reserved"):
        save_checkpoint(path, model, config, model=1)

    # benchmark submaps: float64 (4096, 3) .bin files
    cl = clouds(11, 2, 4096)
    files = []
    for i, c in enumerate(cl):
        f = tmp_path / f"{i}.bin"
        c.astype(np.float64).tofile(f)
        files.append(f)
    embed = checkpoint_embed(path, batch_size=1, threads=2)
    got = embed(files)
    assert got.shape == (2, 256) and got.dtype == np.float32
    want, att = embed_clouds(model, cl)
    np.testing.assert_allclose(got, want, atol=1e-5)
    assert att.shape == (2, 4096)
    assert embed([]).shape == (0, 256)
