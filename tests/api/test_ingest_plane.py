"""The write half of the data plane (service/ingest.py) without HTTP."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from apihelpers import make_settings, pnv_bytes

from service.errors import InvalidInput
from service.factory import get_pipeline
from service.index.catalog import SubmapIn
from service.ingest import ingest

ROOT = Path(__file__).resolve().parents[2]


def test_ingest_stores_and_existing_is_one_query(tiny_model, tmp_path) -> None:
    pipeline = get_pipeline(make_settings(tiny_model, tmp_path / "data"))
    try:
        done = ingest(pipeline, pnv_bytes(0), SubmapIn(id="a", run="r"), fmt="pnv-bin")
        assert done.record.id == "a" and done.record.has_cloud and done.input_points == 4096
        catalog = pipeline.index.catalog
        assert catalog.existing(["a", "b", *[f"x{i}" for i in range(2000)]]) == {"a"}
        assert catalog.existing([]) == set()
    finally:
        pipeline.index.close()


def test_metadata_is_checked_with_the_catalogs_limits() -> None:
    with pytest.raises(InvalidInput):
        SubmapIn(id="bad id")
    with pytest.raises(InvalidInput):
        SubmapIn(run="x" * 257)
    with pytest.raises(InvalidInput):
        SubmapIn(northing=1.0)
    with pytest.raises(InvalidInput):
        SubmapIn(tags={"k": "\x00"})


def test_no_route_private_names_outside_the_api() -> None:
    for path in [*ROOT.glob("bench/*.py"), *ROOT.glob("service/*.py")]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
                "service.api.routes"
            ):
                raise AssertionError(f"{path.name} imports {node.module}")


def test_row_results_are_outcomes_and_the_route_maps_them_to_codes() -> None:
    """The data plane says stored / exists / invalid (with the refusing error); HTTP codes are
    the route's: 201 / 409 / the error's status (415 for a format nobody reads)."""
    from service.api.routes.submaps import row_status
    from service.errors import UnsupportedFormat
    from service.ingest import RunIngested

    report = RunIngested(rows=3)
    row = {"file": "a.bin", "line": 2}
    report.stored("a", row)
    report.fail("b", "taken", row, None)
    report.fail("c", "what is .xyz9", row, UnsupportedFormat)
    report.fail("d", "bad id", row, InvalidInput)
    assert [r.outcome for r in report.created_rows + report.failures] == [
        "stored", "exists", "invalid", "invalid"
    ]  # fmt: skip
    codes = [row_status(r.outcome, r.error) for r in report.created_rows + report.failures]
    assert codes == [201, 409, 415, 422]
    assert report.failed_by == {("exists", None): 1, ("invalid", UnsupportedFormat): 1,
                                ("invalid", InvalidInput): 1}  # fmt: skip
    source = (ROOT / "service" / "ingest.py").read_text()
    assert not [n for n in ("201", "409", "415", "422") if n in source]


def test_one_validator_for_submap_metadata(tiny_model, tmp_path) -> None:
    """SubmapIn is the form's and the catalog's rule alike: lat without lon is refused by both,
    naming the same field (before: the form let it through to be embedded, then the catalog
    refused it; and northing-without-easting named 'easting' here, 'northing' there)."""
    import numpy as np

    for bad, field in (({"lat": 10.0}, "lon"), ({"northing": 1.0}, "easting"),
                       ({"id": "a b"}, "id"), ({"lon": 200.0, "lat": 0.0}, "lon")):  # fmt: skip
        with pytest.raises(InvalidInput) as form:
            SubmapIn(**bad)
        assert form.value.field == field
        pipeline = get_pipeline(make_settings(tiny_model, tmp_path / f"d{field}{len(bad)}"))
        try:
            item = {**bad, "descriptor": np.ones(256, np.float32)}  # the index's model
            with pytest.raises(InvalidInput) as stored:
                pipeline.index.add_many([item])
            assert stored.value.field == field and stored.value.detail == form.value.detail
            assert pipeline.index.count() == 0
        finally:
            pipeline.index.close()


def test_the_pipeline_reports_to_its_observer_without_http(tiny_model, tmp_path) -> None:
    """Stage timings and answers reach whatever observes the pipeline (the service's metrics,
    or a CLI's or bench's own), and a query's answer carries the metres from its prior."""
    from apihelpers import pnv_bytes as cloud

    class Seen:  # an observer of the pipeline's own (service.pipeline.Observer)
        def __init__(self) -> None:
            self.timings: list[set[str]] = []
            self.kinds: list[str] = []

        def stages(self, timings_ms) -> None:
            self.timings.append(set(timings_ms))

        def answered(self, kind) -> None:
            self.kinds.append(kind)

    seen = Seen()
    pipeline = get_pipeline(make_settings(tiny_model, tmp_path / "data"))
    try:
        pipeline.observer = seen
        ingest(pipeline, cloud(0), SubmapIn(id="a", northing=3.0, easting=4.0), fmt="pnv-bin")
        result = pipeline.query(cloud(0), "pnv-bin", near=(0.0, 0.0, 100.0), top_k=1)
        assert seen.kinds == ["ingest", "query"]
        assert {"model", "grouping"} <= seen.timings[0] and "search" in seen.timings[1]
        assert result.distances_m == [5.0]
    finally:
        pipeline.index.close()
