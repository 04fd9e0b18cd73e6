import subprocess
import sys


def test_help_lists_commands() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "service.cli", "--help"], capture_output=True, text=True, check=True
    )
    assert "serve" in out.stdout


def test_evaluate_verify_on_a_small_metric_set(tmp_path) -> None:
    """`pcan evaluate ROOT --verify` on two Oxford places seen by both runs (DH3D, CC BY-NC-SA)."""
    import csv
    import json
    import shutil

    from typer.testing import CliRunner

    from service.cli import app
    from service.paths import OXFORD_DH3D

    pairs = [("2015-03-10-14-18-10/104.bin", "2015-11-13-10-28-08/111.bin"),
             ("2015-03-10-14-18-10/51.bin", "2015-11-13-10-28-08/52.bin")]  # fmt: skip
    wanted = {f for p in pairs for f in p}
    with open(OXFORD_DH3D / "locations.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["file"] in wanted]
    for r in rows:
        (tmp_path / r["file"]).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(OXFORD_DH3D / r["file"], tmp_path / r["file"])
    with open(tmp_path / "locations.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["evaluate", str(tmp_path), "--verify", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "0-5" in res.output and "verified answers: 4, right 4 (100.0 % precision)" in res.output
    report = json.loads((out / "verify.json").read_text())
    assert len(report["records"]) == 4
    band = {b["band"]: b for b in report["bands"]}
    assert band["all"]["queries"] == 4 and band["all"]["recall@1"] == 1.0
    assert band["all"]["verified_precision"] == 1.0 and band["0-5"]["queries"] == 4
    assert 0 <= report["confidence"]["ece"] <= 1 and report["confidence"]["brier"] < 0.1
    assert (out / "reliability.png").stat().st_size > 1000
    bad = CliRunner().invoke(app, ["evaluate", str(out), "--verify"])
    assert bad.exit_code == 2 and "locations.csv" in bad.output
