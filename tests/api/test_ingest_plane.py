"""The write half of the data plane (service/ingest.py) without HTTP."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from apihelpers import make_settings, pnv_bytes

from service.errors import InvalidInput
from service.factory import get_pipeline
from service.ingest import SubmapMeta, ingest

ROOT = Path(__file__).resolve().parents[2]


def test_ingest_stores_and_existing_is_one_query(tiny_model, tmp_path) -> None:
    pipeline = get_pipeline(make_settings(tiny_model, tmp_path / "data"))
    try:
        done = ingest(pipeline, pnv_bytes(0), SubmapMeta(id="a", run="r"), fmt="pnv-bin")
        assert done.record.id == "a" and done.record.has_cloud and done.input_points == 4096
        catalog = pipeline.index.catalog
        assert catalog.existing(["a", "b", *[f"x{i}" for i in range(2000)]]) == {"a"}
        assert catalog.existing([]) == set()
    finally:
        pipeline.index.close()


def test_metadata_is_checked_with_the_catalogs_limits() -> None:
    with pytest.raises(InvalidInput):
        SubmapMeta(id="bad id")
    with pytest.raises(InvalidInput):
        SubmapMeta(run="x" * 257)
    with pytest.raises(InvalidInput):
        SubmapMeta(northing=1.0)
    with pytest.raises(InvalidInput):
        SubmapMeta(tags={"k": "\x00"})


def test_no_route_private_names_outside_the_api() -> None:
    for path in [*ROOT.glob("bench/*.py"), *ROOT.glob("service/*.py")]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
                "service.api.routes"
            ):
                raise AssertionError(f"{path.name} imports {node.module}")
