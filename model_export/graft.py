"""A trained PointNetVLAD served through PCAN's contract, its attention switched off.

PCAN is PointNetVLAD plus an attention branch that weights each point's NetVLAD assignment. With
the branch's last layer zeroed the attention is sigmoid(0) = 0.5 at every point, and a constant
weight cancels in NetVLAD's per-cluster normalisation, so the PCAN graph gives the PointNetVLAD
descriptor exactly. That lets the service (whose ONNX contract is PCAN's) ship a backbone that
learned where PCAN's own attention has not yet (``model_export/LEARNING.md`` section 9).

``python -m model_export.graft runs/pnv/last.pt runs/graft/model.pt --data "pcan synth ..."
--command "..."``, then ``pcan export runs/graft/model.pt --out ... --weights int8-fc``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import torch

from model_export.network import PlaceRecognitionNet, build_network
from model_export.network_embed import load_checkpoint, save_checkpoint

ATTENTION_OFF = "attention branch's output layer zeroed: attention 0.5 at every point"


def graft(pnv: PlaceRecognitionNet, seed: int = 0) -> PlaceRecognitionNet:
    """A PCAN with ``pnv``'s backbone and NetVLAD and a constant attention (0.5), eval mode."""
    if pnv.config.variant != "pointnetvlad":
        raise ValueError(f"needs a pointnetvlad network, got {pnv.config.variant!r}")
    torch.manual_seed(seed)  # the unused branch's other weights: deterministic, never read
    cfg = pnv.config.replace(variant="pcan")
    pcan = build_network(cfg)
    missing, unexpected = pcan.load_state_dict(pnv.state_dict(), strict=False)
    if unexpected or any(not k.startswith("attention.") for k in missing):
        raise ValueError(f"state dicts differ outside the attention branch: {missing, unexpected}")
    with torch.no_grad():
        pcan.attention.head.out.weight.zero_()
        pcan.attention.head.out.bias.zero_()
    return pcan.eval()


def graft_checkpoint(
    src: Path, dest: Path, training: dict[str, Any] | None = None, seed: int = 0
) -> dict:
    """Read a PointNetVLAD checkpoint, write the grafted PCAN (model + provenance only)."""
    model, _, extra = load_checkpoint(src)
    pcan = graft(model, seed=seed)
    state = extra.get("state") or {}
    info = {
        "graft": f"PointNetVLAD {src.name} (step {state.get('global_step')}); {ATTENTION_OFF}",
        "source_step": state.get("global_step"),
        "git_sha": extra.get("git_sha"),
        "train_config": extra.get("train_config"),
        **(training or {}),
    }
    dest.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint(dest, pcan, pcan.config, training=info)
    return info


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path, help="a pointnetvlad checkpoint (pcan train)")
    ap.add_argument("out", type=Path, help="the PCAN checkpoint to write (for pcan export)")
    ap.add_argument("--data", default="", help="the command that made the training data")
    ap.add_argument("--command", default="", help="the command that trained it")
    args = ap.parse_args(argv)
    given = {k: v for k, v in (("data", args.data), ("command", args.command)) if v}
    info = graft_checkpoint(args.checkpoint, args.out, given)
    print(f"{args.out}: {info['graft']}")


if __name__ == "__main__":
    main()
