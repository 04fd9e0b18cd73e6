"""Tests of training (model_export/train.py), its grouping cache and the `pcan train` command."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from model_export.benchmark import build_training_set, read_submap
from model_export.grouping_cache import GroupingCache, compute_inputs
from model_export.real_eval import OXFORD_DIR
from model_export.train import (
    TrainConfig,
    Trainer,
    bn_momentum_for,
    lr_at,
    native_bf16,
    rotation_about_up,
    sample_tuple,
    select_hard_negatives,
    train,
)
from service.pointcloud.grouping import GroupingParams, contract_names, group
from support.toybench import make_toy_benchmark

torch.set_num_threads(2)

# A tiny network: small N and S, narrow features; the layer structure is PCAN's.
SMALL_NET = {"feature_dim": 64, "clusters": 8, "output_dim": 32}


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """A toy benchmark root with dataset "toy"."""
    return make_toy_benchmark(tmp_path_factory.mktemp("bench"), runs=3, n=9, seed=0)


def small_config(toy, out, **kw) -> TrainConfig:
    """A few-step pcan run on the toy benchmark."""
    base = {
        "data": str(toy),
        "dataset": "toy",
        "out": str(out),
        "num_points": 256,
        "num_centroids": 32,
        "network": SMALL_NET,
        "positives": 2,
        "negatives": 2,
        "hard_k": 1,
        "hard_pool": 50,
        "epochs": 2,
        "max_steps_per_epoch": 2,
        "checkpoint_every": 1,
        "eval_every": 1,
        "threads": 2,
        "device": "cpu",
        "progress": False,
        "lr": 1e-4,
    }
    return TrainConfig.from_dict({**base, **kw})


# --- schedules ------------------------------------------------------------------------------------
def test_lr_schedule_steps_every_five_epochs_with_floor():
    cfg = TrainConfig()
    assert [lr_at(e, cfg) for e in (0, 4)] == [5e-5, 5e-5]
    assert lr_at(5, cfg) == pytest.approx(4.5e-5)
    assert lr_at(19, cfg) == pytest.approx(5e-5 * 0.9**3)
    assert lr_at(500, cfg) == 1e-5  # floor
    assert lr_at(3, TrainConfig(lr=1e-3, lr_decay_epochs=1, lr_decay=0.5)) == pytest.approx(1.25e-4)


def test_bn_momentum_schedule_counts_queries_and_rescales():
    cfg = TrainConfig()
    assert bn_momentum_for(0, cfg) == 0.5
    assert bn_momentum_for(199_999, cfg) == 0.5
    assert bn_momentum_for(200_000, cfg) == 0.25
    assert bn_momentum_for(10**9, cfg) == 0.01
    assert bn_momentum_for(100, TrainConfig(bn_decay_step=50)) == 0.125


def test_config_rejects_unknown_keys_and_bad_values(tmp_path):
    with pytest.raises(ValueError, match="unknown TrainConfig keys"):
        TrainConfig.from_dict({"epochz": 3})
    with pytest.raises(ValueError, match="loss"):
        TrainConfig(loss="contrastive")
    with pytest.raises(ValueError, match="variant"):
        TrainConfig(variant="pointnet")
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"_comment": "x", "epochs": 3, "negatives": 4}))
    cfg = TrainConfig.load(path)
    assert (cfg.epochs, cfg.negatives, cfg.tuple_size) == (3, 4, 8)
    assert cfg.override(epochs=None, lr=1e-4).epochs == 3


# --- grouping cache -------------------------------------------------------------------------------
def test_grouping_cache_hit_miss_and_keys(toy, tmp_path):
    params = GroupingParams(num_centroids=64)
    cache = GroupingCache(tmp_path / "cache", params, 512)
    ts = build_training_set(toy, "toy")
    path = ts.submaps[0].path
    first = cache.load(path)
    assert (cache.stats.misses, cache.stats.hits) == (1, 0)
    again = cache.load(path)
    assert (cache.stats.misses, cache.stats.hits) == (1, 1)
    want = compute_inputs(read_submap(path), params, 512)
    assert list(again) == list(contract_names(params))
    for name in want:
        np.testing.assert_array_equal(again[name], want[name])
        np.testing.assert_array_equal(first[name], want[name])
        assert again[name].dtype == want[name].dtype  # int64 indices after the compact storage
    # the key follows the bytes and the parameters
    other_params = GroupingCache(tmp_path / "cache", GroupingParams(num_centroids=32), 512)
    assert other_params.key(path) != cache.key(path)
    assert GroupingCache(tmp_path / "cache", params, 256).key(path) != cache.key(path)
    assert cache.key(ts.submaps[1].path) != cache.key(path)
    # build computes only what is missing; a corrupt file is recomputed
    assert cache.build([s.path for s in ts.submaps[:3]], progress=False) == 2
    cache.entry_path(path).write_bytes(b"garbage")
    np.testing.assert_array_equal(cache.load(path)["group_idx_r3"], want["group_idx_r3"])
    assert cache.stats.corrupt == 1


def test_rotation_about_up_keeps_the_grouping(toy):
    """Rotation keeps distances; float rounding may flip rare near ties. Measured on toy clouds."""
    rng = np.random.default_rng(0)
    ts = build_training_set(toy, "toy")
    params = GroupingParams()
    names = ("centroid_idx", "group_idx_r1", "group_idx_r2", "group_idx_r3", "interp_idx")
    differ = dict.fromkeys(names, 0)
    total = dict.fromkeys(names, 0)
    same_fps = 0
    clouds = [read_submap(s.path) for s in ts.submaps[:12]]
    for xyz in clouds:
        r = rotation_about_up(rng.uniform(-math.pi / 2, math.pi / 2, 1))[0]
        rotated = (xyz @ r.T).astype(np.float32)
        g0, g1 = group(xyz, params), group(rotated, params)
        pairs = [(g0.centroid_idx, g1.centroid_idx), *zip(g0.group_idx, g1.group_idx, strict=True)]
        pairs.append((g0.interp_idx, g1.interp_idx))
        for name, (a, b) in zip(names, pairs, strict=True):
            differ[name] += int((a != b).sum())
            total[name] += a.size
        same_fps += bool(np.array_equal(g0.centroid_idx, g1.centroid_idx))
        # the cached (unrotated) grouping is valid for the rotated cloud: members within r
        cen = rotated[g0.centroid_idx]
        for idx, radius in zip(g0.group_idx, params.radii, strict=True):
            d = np.linalg.norm(rotated[idx] - cen[:, None], axis=-1)
            assert d.max() < radius * (1 + 1e-5)
        # and its interpolation weights agree with weights recomputed on the rotated cloud
        d2 = ((rotated[:, None] - cen[g0.interp_idx]) ** 2).sum(-1)
        w = 1 / np.maximum(d2, 1e-10)
        w /= w.sum(axis=1, keepdims=True)
        close = np.isclose(w, g0.interp_weight, rtol=1e-3, atol=1e-5)
        assert close.mean() > 0.999
    fractions = {k: differ[k] / total[k] for k in names}
    print(f"rotation: identical FPS in {same_fps}/{len(clouds)} clouds; differing {fractions}")
    assert max(fractions.values()) < 0.05


# --- tuples ---------------------------------------------------------------------------------------
def test_select_hard_negatives_is_nearest_first():
    rng = np.random.default_rng(1)
    cand = rng.normal(size=(40, 8)).astype(np.float32)
    q = rng.normal(size=8).astype(np.float32)
    got = select_hard_negatives(q, cand, 5)
    brute = sorted(range(40), key=lambda i: float(((cand[i] - q) ** 2).sum()))[:5]
    assert got.tolist() == brute


def test_sample_tuple_mines_the_nearest_negatives(toy, tmp_path):
    ts = build_training_set(toy, "toy")
    cfg = small_config(toy, tmp_path, negatives=3, hard_k=2, hard_pool=10_000)
    rng = np.random.default_rng(0)
    desc = np.random.default_rng(2).normal(size=(len(ts), 16)).astype(np.float32)
    q = int(ts.queries(2)[0])
    negs = ts.negatives[q]
    desc[negs[3]] = desc[q] + 0.01  # the two nearest to the query, in this order
    desc[negs[7]] = desc[q] + 0.02
    t = sample_tuple(ts, q, cfg, rng, desc)
    assert t.negatives[:2].tolist() == [negs[3], negs[7]]
    assert len(set(t.negatives.tolist())) == 3


def test_tuples_are_valid_and_the_other_negative_is_far_from_all(toy, tmp_path):
    ts = build_training_set(toy, "toy")
    cfg = small_config(toy, tmp_path, positives=2, negatives=4)
    rng = np.random.default_rng(0)
    strict = 0
    for q in ts.queries(2):
        t = sample_tuple(ts, int(q), cfg, rng)
        negs = set(ts.negatives[q].tolist())
        assert set(t.positives.tolist()) <= set(ts.positives[q].tolist())
        assert set(t.negatives.tolist()) <= negs
        assert t.other is not None and t.other != t.query
        assert t.other not in t.negatives
        strict += t.other in negs  # a negative of the query whenever the dataset allows
        assert t.other not in ts.positives[q]
        for n in t.negatives:
            assert t.other not in ts.positives[n]
        assert len(t.all()) == cfg.tuple_size
    assert strict > len(ts.queries(2)) // 2
    assert sample_tuple(ts, int(q), small_config(toy, tmp_path, loss="triplet"), rng).other is None


# --- training -------------------------------------------------------------------------------------
def test_tiny_overfit_loss_decreases(toy, tmp_path):
    cfg = small_config(toy, tmp_path / "overfit", lr=1e-4)
    trainer = Trainer(cfg)
    trainer.load_data()
    t = sample_tuple(trainer.ts, int(trainer.queries[0]), cfg, np.random.default_rng(0))
    from model_export.train import stack_inputs

    clouds = [trainer.cloud(trainer.ts.submaps[i]) for i in t.all()]
    inputs = stack_inputs(clouds, trainer.names, trainer.device)
    losses = [trainer.step_on_inputs(inputs) for _ in range(6)]
    assert losses[0] > 0.1 and np.mean(losses[-3:]) < 0.5 * losses[0], losses


def _state(path):
    payload = torch.load(path, weights_only=True)
    return payload["model"], payload["optimizer"], payload["state"]


def test_run_writes_outputs_and_resume_is_exact(toy, tmp_path):
    # hard negatives in epoch 1 (descriptor cache refreshed once, at its start)
    kw = {"hard_from_epoch": 1, "cache_refresh_steps": 100}
    full = small_config(toy, tmp_path / "full", **kw)
    final = train(full, command="pcan train test")
    out = tmp_path / "full"
    for name in ("config.json", "last.pt", "best.pt", "metrics.jsonl", "eval_final.json"):
        assert (out / name).is_file(), name
    doc = json.loads((out / "config.json").read_text())
    assert doc["train"]["negatives"] == 2 and doc["network"]["num_points"] == 256
    assert doc["git_sha"] and doc["command"] == "pcan train test"
    metrics = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert [m["global_step"] for m in metrics] == [2, 4]
    assert all(0 <= m["ar@1%"] <= 100 for m in metrics)
    assert final is not None and final["global_step"] == 4

    # interrupted after 3 steps (mid epoch 1, descriptor cache already computed), then resumed
    part = small_config(toy, tmp_path / "part", **kw)
    assert train(part, stop_after_steps=3) is None
    assert _state(tmp_path / "part" / "last.pt")[2]["global_step"] == 3
    assert _state(tmp_path / "part" / "last.pt")[2]["desc_cache_step"] == 2
    resumed = Trainer(part, resume=True)
    assert resumed.state.global_step == 3 and resumed.state.step_in_epoch == 1
    assert resumed.descriptors is not None
    assert resumed.optimizer.state_dict()["state"][0]["step"] == 3
    resumed.run()

    m_full, o_full, s_full = _state(out / "last.pt")
    m_part, o_part, s_part = _state(tmp_path / "part" / "last.pt")
    assert s_full["global_step"] == s_part["global_step"] == 4
    for k, v in m_full.items():
        assert torch.equal(v, m_part[k]), k
    for i, st in o_full["state"].items():
        for k, v in st.items():
            assert torch.equal(v, o_part["state"][i][k]), (i, k)


def test_cli_help_and_config_file(toy, tmp_path):
    from service.cli import app

    runner = CliRunner()
    res = runner.invoke(app, ["train", "--help"])
    assert res.exit_code == 0
    for flag in ("--data", "--dataset", "--variant", "--resume", "--config", "--epochs"):
        assert flag in res.output
    recipe = tmp_path / "recipe.json"
    recipe.write_text(json.dumps(small_config(toy, tmp_path / "cli").to_dict()))
    res = runner.invoke(
        app,
        ["train", "--config", str(recipe), "--variant", "pn_max", "--epochs", "1",
         "--out", str(tmp_path / "cli"), "--set", "max_steps_per_epoch=1"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "cli" / "config.json").read_text())
    assert doc["train"]["variant"] == "pn_max" and doc["train"]["max_steps_per_epoch"] == 1
    assert (tmp_path / "cli" / "eval_final.json").is_file()
    # a second fresh run into the same folder is refused; --resume of a finished run is a no-op
    res = runner.invoke(app, ["train", "--config", str(recipe), "--out", str(tmp_path / "cli")])
    assert res.exit_code == 2 and "--resume" in res.output
    res = runner.invoke(app, ["train", "--out", str(tmp_path / "cli"), "--resume"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["train", "--config", str(recipe), "--set", "epochz=1"])
    assert res.exit_code == 2 and "unknown TrainConfig keys" in res.output


@pytest.mark.slow  # over 40 s on CI's 2 cores; -m slow runs it (bench/RESULTS.md, "The suite")
def test_kmeans_vlad_init_and_learning_curve_points(toy, tmp_path):
    """vlad_init=kmeans puts unit centres on the features; curve.jsonl starts at step 0."""
    cfg = small_config(
        toy,
        tmp_path / "curve",
        vlad_init="kmeans",
        vlad_init_clouds=6,
        curve_every_steps=2,
        curve_train_submaps=12,
        epochs=1,
    )
    trainer = Trainer(cfg)
    before = trainer.model.vlad.centers.detach().clone()
    trainer.run()
    points = [
        json.loads(x) for x in (tmp_path / "curve" / "curve.jsonl").read_text().split("\n") if x
    ]
    assert [p["global_step"] for p in points] == [0, 2]
    assert points[0]["loss"] is None and points[1]["loss"] > 0
    for p in points:
        assert 0 <= p["train_recall@1"] <= 1 and 0 <= p["eval_ar@1"] <= 100
        assert ("real_recall@1" in p) == OXFORD_DIR.is_dir()
    # k-means ran before the first step: unit-norm centres, not the random draw
    fresh = Trainer(small_config(toy, tmp_path / "again", vlad_init="kmeans", vlad_init_clouds=6))
    fresh.load_data()
    fresh.init_vlad_kmeans()
    norms = fresh.model.vlad.centers.detach().norm(dim=1)
    assert torch.allclose(norms, torch.ones_like(norms), atol=1e-5)
    assert not torch.allclose(fresh.model.vlad.centers, before)
    with pytest.raises(ValueError, match="vlad_init"):
        TrainConfig(vlad_init="pca")


def test_frozen_bn_keeps_running_statistics_and_still_learns(toy, tmp_path):
    cfg = small_config(toy, tmp_path / "bnf", bn_mode="frozen", lr=1e-3)
    trainer = Trainer(cfg)
    trainer.load_data()
    bns = [m for m in trainer.model.modules() if isinstance(m, torch.nn.BatchNorm1d)]
    before = [b.running_mean.clone() for b in bns]
    t = sample_tuple(trainer.ts, int(trainer.queries[0]), cfg, np.random.default_rng(0))
    from model_export.train import stack_inputs

    clouds = [trainer.cloud(trainer.ts.submaps[i]) for i in t.all()]
    inputs = stack_inputs(clouds, trainer.names, trainer.device)
    losses = [trainer.step_on_inputs(inputs) for _ in range(6)]
    assert all(torch.equal(b.running_mean, m) for b, m in zip(bns, before, strict=True))
    assert np.mean(losses[-3:]) < losses[0], losses
    with pytest.raises(ValueError, match="bn_mode"):
        TrainConfig(bn_mode="ghost")


def test_inbatch_places_near_each_other_and_apart(toy, tmp_path):
    """place_near_m draws a step's places close to its first one (the confusable negatives),
    still place_spacing_m apart; 0 keeps the greedy pick in epoch order."""
    kw = {"sampling": "inbatch", "places_per_step": 3, "views_per_place": 2}
    far = Trainer(small_config(toy, tmp_path / "far", place_spacing_m=25.0, **kw))
    near = Trainer(
        small_config(toy, tmp_path / "near", place_spacing_m=25.0, place_near_m=100.0, **kw)
    )
    for t in (far, near):
        t.load_data()
    xy = far._xy
    order = far.epoch_order(0)
    spread = {"far": [], "near": []}
    for start in range(0, len(order), 3):
        for name, t in (("far", far), ("near", near)):
            idx = t.sample_places(order, start)
            places = idx[::2]
            assert places[0] == int(order[start])
            assert len(idx) == 6
            for a in range(3):
                assert idx[2 * a + 1] in t.ts.positives[places[a]]  # the view is a positive
                for b in range(a):
                    assert np.hypot(*(xy[places[a]] - xy[places[b]])) > 25.0
            d = [np.hypot(*(xy[p] - xy[places[0]])) for p in places[1:]]
            spread[name].append(max(d))
    # the toy's places lie 10 m apart on a line with gaps: near mode falls back to farther
    # places only where 3 places 25 m apart do not fit within 100 m of the first
    near_ok = np.mean(np.array(spread["near"]) <= 100.0)
    assert near_ok >= 0.7, spread["near"]
    assert near_ok > np.mean(np.array(spread["far"]) <= 100.0)
    assert np.mean(spread["far"]) > np.mean(spread["near"])
    with pytest.raises(ValueError, match="place_spacing_m"):
        small_config(toy, tmp_path, place_spacing_m=15.0, **kw)
    small_config(toy, tmp_path, place_spacing_m=15.0)  # tuple sampling does not use it
    with pytest.raises(ValueError, match="place_near_m"):
        small_config(toy, tmp_path, place_spacing_m=25.0, place_near_m=20.0, **kw)


RECIPES = Path(__file__).parents[2] / "model_export" / "recipes"


@pytest.mark.parametrize("recipe", sorted(p.name for p in RECIPES.glob("*.json")))
def test_every_shipped_recipe_is_a_valid_train_config(recipe):
    """A recipe with a typo or a value the checks refuse fails here, not an hour into a run:
    a TrainConfig file, or a staged recipe whose training stages are valid TrainConfigs."""
    from model_export.recipe import Recipe, is_recipe

    path = RECIPES / recipe
    if is_recipe(path):
        staged = Recipe.load(path)
        configs = [TrainConfig.from_dict(s.config) for s in (staged.pretrain, staged.head) if s]
        # a model recipe ends in an export; an experiment may stop at the pretrained backbone
        assert configs and (staged.export is not None or staged.head is None)
    else:
        configs = [TrainConfig.load(path)]
        assert configs[0].data.startswith("data/")
    assert all(cfg.epochs >= 1 and cfg.lr > 0 for cfg in configs)


def test_train_config_refuses_unknown_keys_and_out_of_bounds_values() -> None:
    with pytest.raises(ValueError, match="unknown TrainConfig keys"):
        TrainConfig.from_dict({"lrr": 1e-4})
    with pytest.raises(ValueError, match="lr"):
        TrainConfig(lr=-1.0)
    with pytest.raises(ValueError, match="rotation"):
        TrainConfig(rotation=4.0)
    with pytest.raises(ValueError, match="threads"):
        TrainConfig().override(threads=-1)
    with pytest.raises(ValueError, match="Extra inputs"):
        TrainConfig(lrr=1e-4)
    cfg = TrainConfig.from_dict(TrainConfig(lr=3e-4).to_dict())  # a round trip is exact
    assert cfg == TrainConfig(lr=3e-4)
    with pytest.raises(ValueError, match="frozen"):
        cfg.lr = 1.0


def test_bf16_precision_runs_the_backbone_only_in_bfloat16(toy, tmp_path):
    """precision bf16: the same batch gives nearly float32's first loss, and both learn it; the
    weights stay float32; under autocast NetVLAD keeps float32's gradients (its residuals
    cancel, which bfloat16 gets wrong)."""
    from model_export.train import stack_inputs

    runs = {}
    for precision in ("fp32", "bf16", "auto"):
        cfg = small_config(toy, tmp_path / precision, precision=precision, lr=1e-3)
        trainer = Trainer(cfg)
        trainer.load_data()
        t = sample_tuple(trainer.ts, int(trainer.queries[0]), cfg, np.random.default_rng(0))
        clouds = [trainer.cloud(trainer.ts.submaps[i]) for i in t.all()]
        inputs = stack_inputs(clouds, trainer.names, trainer.device)
        runs[precision] = [trainer.step_on_inputs(inputs) for _ in range(3)]
        assert all(p.dtype == torch.float32 for p in trainer.model.parameters())
    assert math.isclose(runs["bf16"][0], runs["fp32"][0], rel_tol=0.01), runs
    assert runs["bf16"][0] != runs["fp32"][0]  # the forward did run in bfloat16
    assert all(r[-1] < r[0] for r in runs.values()), runs
    # "auto" is one of the two, bf16 exactly where the CPU computes it natively
    assert runs["auto"] == runs[trainer.precision], runs
    assert trainer.precision == ("bf16" if native_bf16(torch.device("cpu")) else "fp32")

    model, grads = trainer.model, {}
    model.eval()
    for on in (False, True):
        model.zero_grad()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=on):
            desc, att = model(*inputs)
        assert desc.dtype == torch.float32 and att.dtype == torch.float32
        (desc[0] @ desc[1:].T).sum().backward()
        grads[on] = model.vlad.centers.grad.flatten().clone()
    cos = torch.nn.functional.cosine_similarity(grads[False], grads[True], dim=0)
    assert cos > 0.99, float(cos)


def test_curve_points_score_a_fresh_town(toy, tmp_path):
    """curve_fresh: every curve point carries that town's AR@1 / AR@5, the recipe's score()."""
    from model_export.recipe import score

    cfg = small_config(toy, tmp_path / "fresh", curve_fresh=str(toy), curve_fresh_dataset="toy")
    trainer = Trainer(cfg.override(curve_real=False))
    trainer.load_data()
    point = trainer.curve_point(None)
    want = score(trainer.model.eval(), str(toy), "toy", oxford=tmp_path / "none")["fresh_town"]
    assert (point["fresh_ar@1"], point["fresh_ar@5"]) == (want["ar1"], want["ar5"])
    assert 0 <= point["fresh_ar@1"] <= point["fresh_ar@5"] <= 100
    line = json.loads((tmp_path / "fresh" / "curve.jsonl").read_text().splitlines()[-1])
    assert line["fresh_ar@1"] == point["fresh_ar@1"]
