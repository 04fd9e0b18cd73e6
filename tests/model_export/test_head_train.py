"""Head-only training on cached features (model_export/head_train.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from model_export.head_train import HeadTrainer, main
from model_export.network_embed import load_checkpoint
from model_export.train import TrainConfig, embed_inputs
from support.toybench import make_toy_benchmark

torch.set_num_threads(2)

SMALL_NET = {"feature_dim": 64, "clusters": 8, "output_dim": 32}


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    return make_toy_benchmark(tmp_path_factory.mktemp("bench"), runs=3, n=9, seed=0)


def config(toy, out, **kw) -> TrainConfig:
    base = {
        "data": str(toy),
        "dataset": "toy",
        "out": str(out),
        "num_points": 256,
        "num_centroids": 32,
        "network": SMALL_NET,
        "sampling": "inbatch",
        "places_per_step": 3,
        "views_per_place": 2,
        "place_spacing_m": 25.0,
        "loss": "contrastive",
        "vlad_init": "kmeans",
        "vlad_init_clouds": 6,
        "curve_train_submaps": 20,
        "curve_real": False,
        "threads": 2,
        "device": "cpu",
        "progress": False,
        "lr": 1e-3,
    }
    return TrainConfig.from_dict({**base, **kw})


@pytest.mark.parametrize("variant", ["pcan", "pointnetvlad"])
def test_the_head_on_banked_features_is_the_network(toy, tmp_path, variant):
    ht = HeadTrainer(config(toy, tmp_path / variant, variant=variant))
    ht.build_bank()
    tr = ht.trainer
    subs = tr.ts.submaps[:10]
    full = embed_inputs(ht.model, [tr.cloud(s) for s in subs], tr.names, tr.device, 4)
    head = ht.embed([str(s.path) for s in subs])
    np.testing.assert_allclose(head, full, atol=1e-5)


@pytest.mark.parametrize(
    "trainable",
    ["vlad", "last", pytest.param("attention", marks=pytest.mark.slow)],  # attention: 70 s+
)
def test_head_training_learns_only_the_head_and_saves_a_checkpoint(toy, tmp_path, trainable):
    ht = HeadTrainer(config(toy, tmp_path / trainable), trainable=trainable)
    before = {k: v.clone() for k, v in ht.model.state_dict().items()}
    points = ht.run(steps=30, curve_every=15)
    assert [p["global_step"] for p in points] == [0, 15, 30]
    assert points[2]["loss"] < points[1]["loss"] or points[2]["loss"] < 0.5
    after = ht.model.state_dict()
    changed = {k for k in before if not torch.equal(before[k], after[k])}
    assert any(k.startswith("vlad.") for k in changed)
    last = "backbone.mlp2.2.linear.weight"
    assert (last in changed) == (trainable == "last")
    assert any(k.startswith("attention.") for k in changed) == (trainable == "attention")
    assert not any(k.startswith(("backbone.mlp1", "backbone.input_tnet")) for k in changed)
    if trainable == "attention":  # the held-out attention gap is tracked on labelled submaps
        assert all(isinstance(p["attention_stable_minus_unstable"], float) for p in points)
    # the checkpoint is the network, not only the head
    model, _, extra = load_checkpoint(ht.save())
    assert extra["state"]["head_trainable"] == trainable
    tr = ht.trainer
    subs = tr.ts.submaps[:6]
    a = embed_inputs(model, [tr.cloud(s) for s in subs], tr.names, tr.device, 3)
    b = embed_inputs(ht.model, [tr.cloud(s) for s in subs], tr.names, tr.device, 3)
    np.testing.assert_allclose(a, b, atol=1e-6)
    if trainable != "last":  # exact: the curve's last point is the network's
        np.testing.assert_allclose(ht.embed([str(s.path) for s in subs]), b, atol=1e-5)


def test_head_training_refuses_what_it_cannot_do(toy, tmp_path):
    with pytest.raises(ValueError, match="trainable"):
        HeadTrainer(config(toy, tmp_path / "x"), trainable="all")
    with pytest.raises(ValueError, match="variant=pcan"):
        HeadTrainer(config(toy, tmp_path / "z", variant="pointnetvlad"), trainable="attention")
    with pytest.raises(ValueError, match="attention_lr"):
        HeadTrainer(config(toy, tmp_path / "w"), trainable="vlad", attention_lr=1e-3)
    with pytest.raises(ValueError, match="inbatch"):
        HeadTrainer(config(toy, tmp_path / "y", sampling="tuple", loss="quadruplet"))


def test_the_attention_branch_gets_its_own_rate(toy, tmp_path):
    ht = HeadTrainer(config(toy, tmp_path / "a"), trainable="attention", attention_lr=3e-3)
    rates = [g["lr"] for g in ht.optimizer.param_groups]
    assert rates == [1e-3, 3e-3]
    att = {id(p) for p in ht.model.attention.parameters()}
    assert {id(p) for p in ht.optimizer.param_groups[1]["params"]} == att


def test_command_line_writes_curve_checkpoint_and_summary(toy, tmp_path, capsys):
    recipe = tmp_path / "r.json"
    recipe.write_text(json.dumps(config(toy, tmp_path / "cli").to_dict()))
    main(["--config", str(recipe), "--steps", "4", "--curve-every", "2", "--set", "lr=0.0005"])
    out = tmp_path / "cli"
    lines = (out / "curve.jsonl").read_text().splitlines()
    assert len(lines) == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["last"]["global_step"] == 4 and (out / "head.pt").is_file()
    assert json.loads(capsys.readouterr().out)["checkpoint"].endswith("head.pt")
    # --steps 0: the initial network (k-means centres), the baseline of every comparison
    main(["--config", str(recipe), "--steps", "0", "--set", f"out={tmp_path / 'init'}"])
    summary = json.loads((tmp_path / "init" / "summary.json").read_text())
    assert summary["first"] == summary["last"] and summary["last"]["global_step"] == 0
    _, _, extra = load_checkpoint(tmp_path / "init" / "head.pt")
    assert extra["state"]["global_step"] == 0


def test_a_bank_is_reused_only_for_the_same_backbone_and_clouds(toy, tmp_path):
    bank = tmp_path / "bank"
    first = HeadTrainer(config(toy, tmp_path / "a"), bank=bank)
    first.build_bank()
    stamp = (bank / "hidden.npy").stat().st_mtime_ns
    again = HeadTrainer(config(toy, tmp_path / "b", lr=1e-4), bank=bank)  # same seed, backbone
    again.build_bank()
    assert (bank / "hidden.npy").stat().st_mtime_ns == stamp
    key = str(again.trainer.ts.submaps[0].path)
    np.testing.assert_array_equal(again.bank.take([key])[0], first.bank.take([key])[0])
    other = HeadTrainer(config(toy, tmp_path / "c", seed=1), bank=bank)  # another backbone
    other.build_bank()
    assert (bank / "hidden.npy").stat().st_mtime_ns != stamp


def test_mined_places_are_the_nearest_descriptors_far_enough_apart(toy, tmp_path):
    ht = HeadTrainer(config(toy, tmp_path / "mine"))
    ht.build_bank()
    ht.refresh()
    tr = ht.trainer
    order = tr.epoch_order(0)
    xy = tr._xy
    idx = ht.mined_places(order, 0)
    places = idx[::2]
    assert places[0] == int(order[0]) and len(idx) == 6
    desc = ht.descriptors
    allowed = [
        int(q) for q in tr.queries if q != places[0] and np.hypot(*(xy[q] - xy[places[0]])) > 25.0
    ]
    nearest = min(allowed, key=lambda q: np.linalg.norm(desc[q] - desc[places[0]]))
    assert places[1] == nearest  # the hardest far-enough place comes first
    with pytest.raises(ValueError, match="place_near_m"):
        HeadTrainer(config(toy, tmp_path / "m2", place_near_m=60.0)).run(2, 0, mine_every=1)


def test_oracle_attention_takes_the_weights_from_the_labels(toy, tmp_path, capsys):
    ht = HeadTrainer(config(toy, tmp_path / "o"))
    ht.build_bank()
    subs = ht._labelled_eval_maps()
    assert subs, "the toy benchmark writes labels"
    keys = [str(s.path) for s in subs[:6]]
    h, _ = ht.bank.take(keys)
    feats = torch.nn.functional.normalize(ht.model.backbone.mlp2[-1](h), dim=-1)
    with torch.inference_mode():
        plain = torch.nn.functional.normalize(ht.model.vlad(feats, None), dim=1).numpy()
    # weight 1 everywhere is NetVLAD without attention, exactly
    np.testing.assert_allclose(ht.oracle_embed(keys, 1.0, 1.0), plain, atol=1e-6)
    unstable = [
        np.isin(ht._point_classes(s, h.shape[1]), ("vehicle", "pedestrian", "vegetation")).any()
        for s in subs[:6]
    ]
    moved = np.abs(ht.oracle_embed(keys, 1.0, 0.0) - plain).max(axis=1) > 1e-4
    assert any(unstable) and list(moved) == unstable  # only clouds holding unstable points move
    main(["--config", str(_recipe(toy, tmp_path)), "--oracle-attention", "0.5", "0"])
    rows = json.loads((tmp_path / "cli_o" / "oracle_attention.json").read_text())
    assert [r["attention"] for r in rows] == [
        "network",
        "uniform",
        "unstable x0.5",
        "unstable x0",
        "control: stable x0",
    ]
    assert all(0.0 <= r["eval_ar@1"] <= r["eval_ar@5"] <= 100.0 for r in rows)
    assert json.loads(capsys.readouterr().out) == rows
    assert not (tmp_path / "cli_o" / "head.pt").exists()  # nothing was trained
    with pytest.raises(SystemExit):
        main(["--config", str(_recipe(toy, tmp_path)), "--oracle-attention", "2"])


def _recipe(toy, tmp_path):
    recipe = tmp_path / "o.json"
    recipe.write_text(json.dumps(config(toy, tmp_path / "cli_o").to_dict()))
    return recipe


def test_init_starts_from_a_checkpoint_of_the_same_network(toy, tmp_path):
    src = HeadTrainer(config(toy, tmp_path / "src", seed=3), trainable="attention")
    src.run(steps=2, curve_every=0)
    ckpt = src.save()
    ht = HeadTrainer(config(toy, tmp_path / "b"), trainable="attention", init=ckpt)
    want = load_checkpoint(ckpt)[0].state_dict()
    got = ht.model.state_dict()
    assert all(torch.equal(want[k], got[k]) for k in want)  # no k-means, no seed-0 weights
    _, _, extra = load_checkpoint(ht.save())
    assert extra["state"]["head_init"] == str(ckpt)
    other = dict(SMALL_NET, clusters=4)
    with pytest.raises(ValueError, match="--init"):
        HeadTrainer(config(toy, tmp_path / "c", network=other), init=ckpt)


@pytest.mark.slow  # two attention trainings, over a minute on 2 cores; reported in RESULTS
def test_supervised_attention_follows_the_labels(toy, tmp_path):
    runs = {}
    for weight in (0.0, 100.0):
        ht = HeadTrainer(
            config(toy, tmp_path / f"l{weight:g}"),
            trainable="attention",
            attention_lr=1e-2,
            attention_labels=weight,
            attention_bn="batch",
        )
        sub = ht.trainer.ts.submaps[0]
        target, mask = ht.attention_targets(sub, 256)
        names = ht._point_classes(sub, 256)
        assert (
            mask.numpy().tolist()
            == np.isin(
                names, ("building", "pole_sign", "vehicle", "pedestrian", "vegetation")
            ).tolist()
        )
        assert target.numpy()[np.isin(names, ("building", "pole_sign"))].min() == 1.0
        assert target.numpy()[np.isin(names, ("vehicle", "pedestrian", "vegetation"))].max() == 0
        runs[weight] = ht.run(steps=40, curve_every=40)[-1]["attention_stable_minus_unstable"]
    # the held-out runs' attention (never trained on) takes the labels' order
    assert runs[100.0] > 0.1 and runs[100.0] > runs[0.0] + 0.05
    with pytest.raises(ValueError, match="attention_labels"):
        HeadTrainer(config(toy, tmp_path / "v"), trainable="vlad", attention_labels=1.0)
    soft = HeadTrainer(
        config(toy, tmp_path / "soft"),
        trainable="attention",
        attention_labels=1.0,
        attention_targets=(0.8, 0.4),
    )
    target, mask = soft.attention_targets(sub, 256)
    assert sorted(set(target.numpy()[mask.numpy()].tolist())) == pytest.approx([0.4, 0.8])
    with pytest.raises(ValueError, match="attention_targets"):
        HeadTrainer(config(toy, tmp_path / "t"), trainable="attention", attention_targets=(1, 2))
    with pytest.raises(ValueError, match="attention_bn"):
        HeadTrainer(config(toy, tmp_path / "v"), trainable="vlad", attention_bn="batch")
    with pytest.raises(SystemExit):
        main(["--config", str(_recipe(toy, tmp_path)), "--attention-labels", "-1"])


def test_batch_statistics_train_the_attention_and_are_re_estimated_at_the_end(toy, tmp_path):
    ht = HeadTrainer(
        config(toy, tmp_path / "bn"), trainable="attention", attention_lr=1e-2, attention_bn="batch"
    )
    bns = ht._attention_bns()
    assert len(bns) > 10
    frozen = backbone_stats(ht)
    ht.run(steps=3, curve_every=0)
    assert not any(bn.training for bn in bns)  # eval mode outside a step
    assert all(bn.momentum == ht.trainer.net_cfg.bn_momentum for bn in bns)
    # the re-estimated statistics are the training clouds' mean: a second pass changes nothing
    stats = [bn.running_mean.clone() for bn in bns]
    assert any(s.abs().max() > 0 for s in stats)  # no longer the initial zeros
    ht.recalibrate_attention_bn()
    for bn, s in zip(bns, stats, strict=True):
        torch.testing.assert_close(bn.running_mean, s, rtol=1e-5, atol=1e-6)
    # the backbone's BNs never leave their frozen statistics
    assert all(torch.equal(a, b) for a, b in zip(backbone_stats(ht), frozen, strict=True))


def backbone_stats(ht):
    bns = [m for m in ht.model.backbone.modules() if isinstance(m, torch.nn.BatchNorm1d)]
    return [t.clone() for m in bns for t in (m.running_mean, m.running_var)]
