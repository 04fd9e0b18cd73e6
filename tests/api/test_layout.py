"""The one run-layout reader (service/layout.py): folders, CSVs, archives, `pcan synth` runs."""

from __future__ import annotations

import io
import tarfile
from pathlib import Path

import pytest
from apihelpers import W, pnv_bytes
from fastapi.testclient import TestClient

from service.archive import read_archive
from service.commands.ingest import find_rows
from service.errors import InvalidInput
from service.layout import EVAL_CSV, EVAL_FOLDER, TRAIN_CSV, TRAIN_FOLDER, TRUE_EVAL_CSV, read_run


@pytest.fixture(scope="module")
def synth_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One run folder of a `pcan synth --size small` town (4 CSVs, two cloud folders, labels)."""
    from model_export.synth.generate import generate

    root = tmp_path_factory.mktemp("synth")
    generate(root, size="small", runs=2, workers=1, plot=False)
    return root / "town" / "run_00"


def _tar(folder: Path) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tf:
        tf.add(folder, arcname=folder.name)
    return buf.getvalue()


def _n_rows(csv: Path) -> int:
    return len(csv.read_text().splitlines()) - 1


def test_a_synth_run_folder_tar_ingests(client: TestClient, synth_run: Path) -> None:
    assert len(list(synth_run.glob("*.csv"))) == 4
    want = _n_rows(synth_run / EVAL_CSV)
    files = {"file": ("run_00.tar.gz", _tar(synth_run), "application/gzip")}
    r = client.post("/v1/submaps/bulk", data={"run": "run_00"}, files=files, headers=W)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["csv"] == f"run_00/{EVAL_CSV}"
    assert body["rows"] == want and body["created"] == want and body["failed"] == 0
    assert {x["member"].split("/")[1] for x in body["results"]} == {EVAL_FOLDER}
    assert client.get("/v1/submaps").json()["total"] == want


def test_the_reader_picks_the_splits_csv(synth_run: Path) -> None:
    eval_rows = read_run(synth_run)
    assert Path(eval_rows.csv).name == EVAL_CSV and not eval_rows.missing
    assert all(Path(r.file).parent.name == EVAL_FOLDER for r in eval_rows.rows)
    train = read_run(synth_run, split="train")
    assert Path(train.csv).name == TRAIN_CSV and not train.missing
    assert all(Path(r.file).parent.name == TRAIN_FOLDER for r in train.rows)
    members = read_archive(_tar(synth_run))
    assert read_run(members).csv == f"run_00/{EVAL_CSV}"
    assert read_run(members, split="train").csv == f"run_00/{TRAIN_CSV}"
    # pcan ingest reads the same rows, ids RUN_TIMESTAMP
    csv_path, rows = find_rows(synth_run)
    assert csv_path.name == EVAL_CSV and len(rows) == len(eval_rows.rows)
    assert rows[0].id == f"run_00_{eval_rows.rows[0].timestamp}" and rows[0].format == "pnv-bin"


def _archive(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tf:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tf.addfile(info, io.BytesIO(data))
    return buf.getvalue()


def test_csv_choice_without_the_named_csv() -> None:
    cloud = pnv_bytes(0)
    rows = b"timestamp,northing,easting\n1000,1.0,2.0\n"
    # a sidecar is never read as the run's positions; another CSV is, when it is the only one
    one = read_run(read_archive(_archive({f"r/{TRUE_EVAL_CSV}": rows, "r/a.csv": rows})))
    assert one.csv == "r/a.csv" and one.rows[0].present is False
    # several CSVs: the one whose rows name present clouds, else refused (not guessed)
    b = b"timestamp,northing,easting\n7,0,0\n"
    with pytest.raises(InvalidInput, match="exactly one locations CSV"):
        read_run(read_archive(_archive({"r/a.csv": rows, "r/b.csv": b})))
    picked = read_run(read_archive(_archive({"r/a.csv": rows, "r/b.csv": b, "r/x/7.bin": cloud})))
    assert picked.csv == "r/b.csv" and picked.rows[0].file == "r/x/7.bin"
    with pytest.raises(InvalidInput, match="exactly one locations CSV"):
        read_run(read_archive(_archive({"r/a.csv": b, "r/b.csv": b, "r/x/7.bin": cloud})))
    with pytest.raises(InvalidInput, match="header"):
        read_run(read_archive(_archive({"r/a.csv": b"time,n,e\n1,2,3\n"})))


def test_folder_with_a_file_column_csv(tmp_path: Path) -> None:
    (tmp_path / "clouds").mkdir()
    (tmp_path / "clouds" / "22.bin").write_bytes(b"\0" * 12)
    (tmp_path / "locations.csv").write_text(
        "file,northing,easting,run,index\nclouds/22.bin,1,2,r,7\n"
    )
    table = read_run(tmp_path)
    assert table.layout == "file" and not table.missing
    (row,) = table.rows
    assert row.key == "7" and row.run == "r" and Path(row.file) == (tmp_path / "clouds/22.bin")


def test_pnv_order_wins_over_a_file_column(tmp_path: Path) -> None:
    (tmp_path / EVAL_FOLDER).mkdir()
    (tmp_path / EVAL_FOLDER / "5.bin").write_bytes(pnv_bytes(0))
    (tmp_path / EVAL_CSV).write_text("timestamp,northing,easting,file\n5,1,2,other.bin\n")
    table = read_run(tmp_path)
    assert table.layout == "pnv" and not table.missing and table.rows[0].key == "5"
