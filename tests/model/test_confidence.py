"""The calibrated confidence (service/confidence.py, model_export/calibrate.py): the shipped
calibration belongs to the shipped model, `pcan calibrate` rebuilds it from the shared Oxford
submaps (CC BY-NC-SA 4.0) and generated garbage, and its pieces do what they say."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from model_export.calibrate import fit_logistic
from model_export.verify_eval import brier, ece
from service.confidence import CONFIDENCE_NAME, GROUPS, ConfidenceModel, feature_row, group_of
from service.model.manifest import load_manifest
from service.paths import OXFORD_DH3D
from service.pointcloud.registration import Alignment
from service.settings import DEMO_MODEL

SHIPPED = DEMO_MODEL.parent / CONFIDENCE_NAME


def test_the_shipped_calibration_is_the_shipped_models() -> None:
    model = ConfidenceModel.load(SHIPPED)
    assert set(model.groups) == set(GROUPS)
    assert model.meta["model_sha256"] == load_manifest(DEMO_MODEL).sha256
    assert model.meta["command"].startswith("pcan calibrate")
    held = model.meta["leave_one_run_out"]["served"]
    assert held["ece_all"] <= 0.05 and held["brier_all"] < 0.1


def test_probabilities_follow_the_evidence() -> None:
    model = ConfidenceModel.load(SHIPPED)
    good = Alignment(np.eye(4), 0.85, 0.25, 0.8, True, 0.86, 1.0, 400.0, 0.55)
    weak = Alignment(np.eye(4), 0.2, 0.33, 0.5, False, 0.25, 0.9, 300.0, 0.08)
    p_verified = model.probability(feature_row([0.2, 0.5], "verified", good, 0.5), "verified")
    p_aligned = model.probability(feature_row([0.6, 0.62], "not_in_map", weak, 0.5), "not_in_map")
    p_refused = model.probability(
        feature_row([1.1, 1.2], "unverifiable", None, 0.5), "unverifiable"
    )
    assert p_verified > 0.9 > 0.2 > p_aligned and p_refused < 0.05
    assert group_of("ambiguous") == "refused" and group_of("off") == "descriptor"
    assert group_of("unavailable") == "descriptor" and group_of("unknown") == "aligned"


def test_a_malformed_calibration_is_refused(tmp_path) -> None:
    d = json.loads(SHIPPED.read_text())
    broken = tmp_path / "c.json"
    del d["groups"]["aligned"]
    broken.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="no 'aligned' model"):
        ConfidenceModel.load(broken)
    d = json.loads(SHIPPED.read_text())
    d["groups"]["verified"]["features"] = ["d1"]
    broken.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="features"):
        ConfidenceModel.load(broken)


def test_fit_logistic_recovers_a_known_model() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(4000, 2)) * [2.0, 0.5] + [1.0, -1.0]
    z = 0.5 + 1.5 * (x[:, 0] - 1.0) / 2.0 - 2.0 * (x[:, 1] + 1.0) / 0.5
    y = (rng.uniform(size=4000) < 1 / (1 + np.exp(-z))).astype(float)
    m = fit_logistic(x, y, ("a", "b"), l2=0.0)
    assert np.allclose(m.weights, [1.5, -2.0], atol=0.2) and abs(m.bias - 0.5) < 0.15
    p = np.array([m.predict({"a": a, "b": b}) for a, b in x])
    assert ece(p, y) < 0.03 and brier(p, y) < 0.2
    shrunk = fit_logistic(x, y, ("a", "b"))  # the default ridge pulls the weights in
    assert 0 < shrunk.weights[0] < m.weights[0] and m.weights[1] < shrunk.weights[1] < 0


def test_ece_and_brier() -> None:
    y = np.array([1, 0, 1, 0.0])
    assert ece(np.array([1, 0, 1, 0.0]), y) == 0 and brier(np.array([1, 0, 1, 0.0]), y) == 0
    assert math.isclose(ece(np.full(4, 0.5), y), 0.0)  # 0.5 predicted, half right
    assert math.isclose(ece(np.full(4, 0.9), y), 0.4)
    assert math.isclose(brier(np.full(4, 0.5), y), 0.25)


@pytest.mark.slow  # 84 s on a quiet 2-core Zen 3; bench/RESULTS.md reports its runs
@pytest.mark.skipif(not OXFORD_DH3D.is_dir(), reason="shared Oxford data not present")
def test_pcan_calibrate_rebuilds_the_shipped_calibration(tmp_path) -> None:
    from service.cli import app

    out = tmp_path / CONFIDENCE_NAME
    res = CliRunner().invoke(
        app, ["calibrate", "--out", str(out), "--report", str(tmp_path / "report")]
    )
    assert res.exit_code == 0, res.output
    assert "ECE" in res.output and "highest held-out confidence" in res.output
    assert (tmp_path / "report" / "reliability.png").stat().st_size > 5000
    got, want = json.loads(out.read_text()), json.loads(SHIPPED.read_text())
    for name in GROUPS:
        g, w = got["groups"][name], want["groups"][name]
        assert g["features"] == w["features"]
        # 2e-3: the fit moved by up to 2e-4 between sessions on the same CPU kind, back and forth
        # (-0.0448216, -0.0448129, -0.0448216; not isolated: likely the versions of the unpinned
        # numeric stack a fresh install brings); a changed feature, query set or gate moves it
        # by orders of magnitude more
        for key in ("mean", "std", "weights"):
            assert np.allclose(g[key], w[key], rtol=2e-3, atol=1e-5), (name, key)
        assert math.isclose(g["bias"], w["bias"], rel_tol=2e-3, abs_tol=1e-5)
    report = json.loads((tmp_path / "report" / "report.json").read_text())
    assert report["n_oxford"] == 69 and report["n_town"] == 40 and report["n_garbage"] >= 20
