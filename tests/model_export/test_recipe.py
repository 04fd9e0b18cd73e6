"""``pcan train RECIPE``: the staged runner on the toy benchmark, end to end (pretrain, graft,
head, export with a reference check), resumable and refusing what cannot run."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from model_export.recipe import Recipe, RecipeRunner
from model_export.train import TrainConfig
from service.cli import app
from support.toybench import make_toy_benchmark

SMALL_NET = {"feature_dim": 64, "clusters": 8, "output_dim": 32}
COMMON = {
    "dataset": "toy",
    "num_points": 256,
    "num_centroids": 32,
    "network": SMALL_NET,
    "positives": 2,
    "negatives": 2,
    "hard_mining": False,
    "sampling": "inbatch",
    "loss": "contrastive",
    "places_per_step": 3,
    "views_per_place": 2,
    "place_spacing_m": 45.0,
    "pos_m": 10.0,
    "epochs": 50,
    "max_steps_per_epoch": 2,
    "checkpoint_every": 0,
    "eval_every": 0,
    "curve_real": False,
    "cache_workers": 1,
    "progress": False,
    "log_every": 0,
}


@pytest.fixture(scope="module")
def toy(tmp_path_factory) -> Path:
    return make_toy_benchmark(tmp_path_factory.mktemp("bench"), runs=3, n=12, seed=0)


def _recipe(toy: Path, **extra) -> dict:
    rec = {
        "description": "toy",
        "threads": 1,
        "data": {"root": str(toy), "fresh_root": str(toy), "fresh_dataset": "toy"},
        "pretrain": {
            "steps": 3,
            "chunk": 2,
            "score": True,
            "config": {**COMMON, "variant": "pointnetvlad", "vlad_init": "kmeans",
                       "vlad_init_clouds": 8},
        },
        "graft": {},
        "head": {
            "trainable": "attention",
            "steps": 2,
            "curve_every": 1,
            "attention_lr": 0.01,
            "attention_labels": 1.0,
            "attention_bn": "batch",
            "config": {**COMMON, "variant": "pcan", "curve_train_submaps": 10},
        },
        "export": {"weights": "fp32", "evaluate": True, "clouds": 20,
                   "preprocess": {"crop_radius_m": 25.0, "crop_box_m": None}},
    }  # fmt: skip
    rec.update(extra)
    return rec


@pytest.mark.slow  # over 40 s on CI's 2 cores; -m slow runs it (bench/RESULTS.md, "The suite")
def test_recipe_runs_every_stage_resumes_and_checks_against_a_reference(
    toy: Path, tmp_path: Path
) -> None:
    path = tmp_path / "recipe.json"
    path.write_text(json.dumps(_recipe(toy)))
    work = tmp_path / "work"
    res = CliRunner().invoke(app, ["train", str(path), "--work", str(work)])
    assert res.exit_code == 0, res.output
    for stage in ("data", "pretrain", "graft", "head", "export"):
        assert (work / stage / "stage.json").is_file(), stage
    pre = json.loads((work / "pretrain" / "stage.json").read_text())["outputs"]
    assert pre["steps"] == 3 and pre["variant"] == "pointnetvlad"
    for when in ("untrained", "trained"):  # scored before and after in the same run
        assert 0.0 <= pre["scores"][when]["fresh_town"]["ar1"] <= 100.0
    manifest = json.loads((work / "export" / "manifest.json").read_text())
    training = manifest["training"]
    assert training["recipe_file"] == str(path) and len(training["recipe_sha256"]) == 64
    assert training["command"].startswith("pcan train")
    assert set(training["stages"]) == {"data", "pretrain", "graft", "head"}
    assert manifest["evaluation"]["n_pairs"] > 0
    # the crop the model was trained with reaches the service through the manifest
    assert manifest["preprocess"]["crop_radius_m"] == 25.0
    assert manifest["preprocess"]["crop_box_m"] is None

    # a rerun skips every finished stage
    again = CliRunner().invoke(app, ["train", str(path), "--work", str(work)])
    assert again.exit_code == 0 and again.output.count("skipped") == 5, again.output

    # the same recipe in a second folder rebuilds the same model, and the reference check says so
    ref = tmp_path / "ref"
    shutil.copytree(work / "export", ref)
    rec = _recipe(toy, export={"weights": "fp32", "evaluate": False, "clouds": 20,
                               "reference": str(ref)})  # fmt: skip
    path2 = tmp_path / "recipe2.json"
    path2.write_text(json.dumps(rec))
    work2 = tmp_path / "work2"
    res = CliRunner().invoke(app, ["train", str(path2), "--work", str(work2)])
    assert res.exit_code == 0, res.output
    check = json.loads((work2 / "export" / "stage.json").read_text())["outputs"]["reference"]
    assert check["passed"] and check["min_cosine"] > 0.9999

    # --stage head alone reruns it; a changed head invalidates the export after it
    rec["head"]["steps"] = 3
    rec["head"]["config"]["lr"] = 0.05  # NetVLAD moves far from the reference
    path2.write_text(json.dumps(rec))
    r = RecipeRunner(Recipe.load(path2), work2, recipe_path=path2, echo=lambda _: None)
    assert r.marker("pretrain") is not None and r.marker("head") is None
    assert r.marker("export") is None
    res = CliRunner().invoke(app, ["train", str(path2), "--work", str(work2), "--stage", "head"])
    assert res.exit_code == 0, res.output
    assert r.marker("head") is not None and r.marker("export") is None
    # a model trained differently fails the reference gate with exit code 1
    res = CliRunner().invoke(app, ["train", str(path2), "--work", str(work2), "--stage", "export"])
    assert res.exit_code == 1 and "differs" in res.output, res.output


def test_recipe_errors_are_clear(toy: Path, tmp_path: Path) -> None:
    path = tmp_path / "r.json"
    bad = _recipe(toy)
    bad["pretrain"]["stepz"] = 3
    path.write_text(json.dumps(bad))
    res = CliRunner().invoke(app, ["train", str(path), "--work", str(tmp_path / "w")])
    assert res.exit_code == 2 and "stepz" in res.output
    path.write_text(json.dumps(_recipe(toy)))
    res = CliRunner().invoke(
        app, ["train", str(path), "--work", str(tmp_path / "w"), "--stage", "head"]
    )
    assert res.exit_code == 2 and "has not finished" in res.output
    res = CliRunner().invoke(app, ["train", str(path), "--stage", "nope"])
    assert res.exit_code == 2 and "--stage must be one of" in res.output
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps(COMMON))
    res = CliRunner().invoke(app, ["train", str(cfg)])
    assert res.exit_code == 2 and "--config" in res.output
    no_pre = _recipe(toy)
    del no_pre["pretrain"]
    path.write_text(json.dumps(no_pre))
    res = CliRunner().invoke(app, ["train", str(path)])
    assert res.exit_code == 2 and "needs a pretrain stage" in res.output
    mixed = {"train": {"sensor": "pushbroom,spinning64", "single_scan": True}}
    assert Recipe.model_validate({"data": mixed}).data.train.sensor == "pushbroom,spinning64"
    for sensor in ("pushbroom,velodyne", "pushbroom"):
        bad = {"data": {"train": {"sensor": sensor, "single_scan": True}}}
        path.write_text(json.dumps(bad))
        res = CliRunner().invoke(app, ["train", str(path)])
        assert res.exit_code == 2 and ("velodyne" in res.output or "spinning" in res.output)


def test_the_demo_recipe_is_the_shipped_models_configuration() -> None:
    """The committed recipe trains with exactly the settings the shipped manifest records."""
    root = Path(__file__).resolve().parents[2]
    recipe_path = root / "model_export" / "recipes" / "demo_model.json"
    recipe = Recipe.load(recipe_path)
    m = json.loads((root / "service" / "model" / "demo" / "manifest.json").read_text())
    runner = RecipeRunner(recipe, Path("/nonexistent"), recipe_path=recipe_path)
    data = {"train": "D", "dataset": "town"}
    pairs = [(recipe.pretrain, m["training"]["base"]["train_config"])]
    pairs.append((recipe.head, m["training"]["head_train_config"]))
    paths = ("data", "out", "cache_dir", "device")  # where it runs, not what it computes
    defaults = TrainConfig().to_dict()
    for stage, shipped in pairs:
        cfg = runner._train_config(stage, data, Path("O")).to_dict()
        # fields added after the model was made must sit at their defaults (the old behaviour)
        added = {k: v for k, v in cfg.items() if k not in shipped}
        assert added == {k: defaults[k] for k in added}
        assert {k: v for k, v in cfg.items() if k not in paths and k in shipped} == {
            k: v for k, v in shipped.items() if k not in paths
        }
    assert recipe.pretrain.steps == m["training"]["base"]["source_step"]


def test_an_interrupted_pretrain_resumes_to_the_same_weights(toy: Path, tmp_path: Path) -> None:
    """A pretrain stopped after 2 steps (here: a recipe asking for 2, then for 4) continues
    from its last.pt and ends where an uninterrupted 4-step run ends."""
    import torch

    from model_export.network_embed import load_checkpoint

    def recipe(steps: int) -> Recipe:
        rec = _recipe(toy)
        rec["pretrain"].update(steps=steps, score=False)
        for k in ("graft", "head", "export"):
            del rec[k]
        return Recipe.model_validate(rec)

    quiet = {"echo": lambda _: None}
    RecipeRunner(recipe(4), tmp_path / "straight", **quiet).run()
    RecipeRunner(recipe(2), tmp_path / "cut", **quiet).run()
    lines: list[str] = []
    RecipeRunner(recipe(4), tmp_path / "cut", echo=lines.append).run()
    assert any("resuming" in line and "step 2" in line for line in lines), lines
    a = load_checkpoint(tmp_path / "straight" / "pretrain" / "last.pt")[0].state_dict()
    b = load_checkpoint(tmp_path / "cut" / "pretrain" / "last.pt")[0].state_dict()
    assert a.keys() == b.keys()
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=0, atol=0, msg=k)


def test_the_module_runs_a_recipe_without_the_cli(toy: Path, tmp_path: Path, capsys) -> None:
    """``python -m model_export.recipe`` (the GPU machine's entry, no typer): the pretrain stage
    with curves that score the fresh town, then a rerun that skips it; errors exit 2."""
    from model_export.recipe import main

    rec = _recipe(toy)
    rec["pretrain"].update(steps=2, score=False, curve_fresh=True)
    rec["pretrain"]["config"]["curve_every_steps"] = 2
    for k in ("graft", "head", "export"):
        del rec[k]
    path = tmp_path / "r.json"
    path.write_text(json.dumps(rec))
    work = tmp_path / "w"
    assert main([str(path), "--work", str(work), "--threads", "1"]) == 0
    curve = [json.loads(x) for x in (work / "pretrain" / "curve.jsonl").read_text().splitlines()]
    assert [p["global_step"] for p in curve] == [0, 2]
    assert all(0 <= p["fresh_ar@1"] <= 100 for p in curve)
    stage = json.loads((work / "pretrain" / "stage.json").read_text())
    assert stage["outputs"]["train_config"]["curve_fresh"] == str(toy)
    assert main([str(path), "--work", str(work), "--threads", "1"]) == 0
    assert "done before" in capsys.readouterr().out
    assert main([str(path), "--work", str(work), "--threads", "1", "--force"]) == 0
    assert len((work / "pretrain" / "curve.jsonl").read_text().splitlines()) >= 2
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"data": {"root": str(tmp_path / "missing")}}))
    assert main([str(bad), "--work", str(tmp_path / "w2")]) == 2
    with pytest.raises(SystemExit) as err:
        main([str(tmp_path / "nothing.json")])
    assert err.value.code == 2


def test_a_data_root_that_is_not_a_folder_is_refused(tmp_path: Path) -> None:
    """A recipe naming a training or fresh root that does not exist fails in the data stage,
    not later in a trainer with an empty dataset."""
    from model_export.recipe import Recipe, RecipeRunner

    for key in ("root", "fresh_root"):
        data = {"root": str(tmp_path), key: str(tmp_path / "missing")}
        rec = Recipe.model_validate({"data": data})
        with pytest.raises(ValueError, match=f"data.{key}: .*missing is not a folder"):
            RecipeRunner(rec, tmp_path / f"w-{key}").run()


def test_sensor_faults_reach_the_town_and_its_key_only_when_set(tmp_path: Path) -> None:
    """TownSpec's fault fields: off, the data stage keeps the key it had before they existed
    (earlier work folders stay valid); on, the key changes; out of bounds, refused."""
    from model_export.recipe import Recipe, RecipeRunner

    town = {"runs": 2, "size": "small", "sensor": "spinning64", "single_scan": True}
    keys = {}
    for name, extra in (("off", {}), ("zero", {"beam_dropout": 0.0}), ("on", {"range_cut": 0.3})):
        rec = Recipe.model_validate({"data": {"train": {**town, **extra}}})
        keys[name] = RecipeRunner(rec, tmp_path / name).key("data")
    # "off" as the code before the fields (1e26115) keyed it
    assert keys["off"] == keys["zero"] == "360cee3a9e6aca9e" != keys["on"]
    with pytest.raises(ValueError, match="beam_dropout"):
        Recipe.model_validate({"data": {"train": {**town, "beam_dropout": 0.9}}})
