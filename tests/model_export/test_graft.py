"""A PointNetVLAD grafted into PCAN's graph gives its descriptor exactly, attention 0.5."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from model_export.graft import graft, graft_checkpoint, main
from model_export.network import NetworkConfig, build_network
from model_export.network_embed import embed_clouds, load_checkpoint, save_checkpoint

SMALL = {"feature_dim": 64, "clusters": 8, "output_dim": 32, "num_points": 256}
SMALL |= {"num_centroids": 32}


def _pnv(seed: int = 3):
    torch.manual_seed(seed)
    net = build_network(NetworkConfig(variant="pointnetvlad", **SMALL))
    with torch.no_grad():  # BN statistics away from their defaults, as a trained network's
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm1d):
                m.running_mean.uniform_(-0.2, 0.2)
                m.running_var.uniform_(0.5, 2.0)
    return net.eval()


def _clouds(n: int = 3) -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.normal(0, 0.3, size=(n, SMALL["num_points"], 3)).astype(np.float32)


def test_the_grafted_pcan_gives_the_pointnetvlad_descriptor() -> None:
    pnv = _pnv()
    pcan = graft(pnv)
    assert pcan.config.variant == "pcan" and pcan.attention is not None
    want, _ = embed_clouds(pnv, _clouds())
    got, att = embed_clouds(pcan, _clouds())
    np.testing.assert_allclose(got, want, atol=2e-6)
    assert att.shape == (3, SMALL["num_points"]) and np.all(att == 0.5)


def test_a_pcan_with_its_own_attention_differs() -> None:
    """The check above can fail: an attention branch that is not switched off moves the
    descriptor."""
    pcan = graft(_pnv())
    with torch.no_grad():
        pcan.attention.head.out.weight.fill_(1.0)
        pcan.attention.head.hidden.linear.weight.mul_(10.0)
    got, att = embed_clouds(pcan, _clouds())
    want, _ = embed_clouds(_pnv(), _clouds())
    assert att.std() > 0.005 and np.abs(got - want).max() > 2e-5  # 10x the tolerance above


def test_only_a_pointnetvlad_is_grafted() -> None:
    with pytest.raises(ValueError, match="pointnetvlad"):
        graft(build_network(NetworkConfig(variant="pcan", **SMALL)))


def test_the_checkpoint_carries_provenance_for_the_manifest(tmp_path: Path) -> None:
    pnv = _pnv()
    src = tmp_path / "pnv.pt"
    save_checkpoint(src, pnv, pnv.config, state={"global_step": 120}, git_sha="abc")
    dest = tmp_path / "graft" / "model.pt"
    main([str(src), str(dest), "--data", "pcan synth x", "--command", "train it"])
    model, cfg, extra = load_checkpoint(dest)
    assert cfg.variant == "pcan"
    info = extra["training"]
    assert info["data"] == "pcan synth x" and info["command"] == "train it"
    assert info["source_step"] == 120 and info["git_sha"] == "abc" and "0.5" in info["graft"]
    np.testing.assert_allclose(
        embed_clouds(model, _clouds())[0], embed_clouds(pnv, _clouds())[0], atol=2e-6
    )
    assert graft_checkpoint(src, tmp_path / "again.pt")["source_step"] == 120
