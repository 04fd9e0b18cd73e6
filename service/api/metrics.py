"""Prometheus metrics, one registry per app (so tests can build many apps)."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, Info

_LATENCY_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 2.0, 5.0, 10.0, 30.0)
_STAGE_BUCKETS = (0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.2, 0.35, 0.5, 1.0, 2.0)


class Metrics:
    """The service's metrics."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        r = self.registry
        self.requests = Counter(
            "pcan_http_requests_total", "HTTP requests.", ["route", "method", "status"], registry=r
        )
        self.latency = Histogram(
            "pcan_http_request_duration_seconds",
            "HTTP request latency.",
            ["route", "method"],
            buckets=_LATENCY_BUCKETS,
            registry=r,
        )
        self.errors = Counter(
            "pcan_http_errors_total", "HTTP error answers by status.", ["status"], registry=r
        )
        self.stage = Histogram(
            "pcan_stage_duration_seconds",
            "Data-path stage latency (decode, preprocess, grouping, model, search).",
            ["stage"],
            buckets=_STAGE_BUCKETS,
            registry=r,
        )
        self.index_size = Gauge("pcan_index_submaps", "Submaps in the map index.", registry=r)
        self.ingests = Counter("pcan_ingests_total", "Submaps ingested.", ["result"], registry=r)
        self.queries = Counter("pcan_queries_total", "Queries answered.", registry=r)
        # pcan_model_engine_info{engine, precision} 1: what the engine choice at start kept
        self.engine = Info("pcan_model_engine", "Model engine and precision in use.", registry=r)
        # admission control; label values are closed sets (service/api/admission.py)
        self.admission_queued = Gauge(
            "pcan_admission_queued", "Requests waiting for a slot.", ["kind"], registry=r
        )
        self.admission_running = Gauge(
            "pcan_admission_running", "Requests (or their threads) holding a slot.", ["kind"],
            registry=r,
        )  # fmt: skip
        self.admission_shed = Counter(
            "pcan_admission_shed_total",
            "Requests refused by admission control (503/429 with Retry-After).",
            ["kind", "reason"],
            registry=r,
        )
        self.work_cancelled = Counter(
            "pcan_work_cancelled_total",
            "Work stopped before a stage (deadline passed or client gone); stage: the one skipped.",
            ["kind", "reason", "stage"],
            registry=r,
        )
        self.slow_clients = Counter(
            "pcan_slow_clients_total",
            "Requests or connections closed as too slow (body/header/drain) or too many.",
            ["reason"],
            registry=r,
        )

    # the data path's observer (service.pipeline.Observer): the pipeline reports to it
    def answered(self, kind: str) -> None:
        """One answer of the pipeline; ingests are counted by outcome where the request ends
        (``ingests``: a refused upload never reaches the pipeline)."""
        if kind == "query":
            self.queries.inc()

    def stages(self, timings_ms: dict[str, float]) -> None:
        """Record one request's stage timings."""
        for stage, ms in timings_ms.items():
            self.stage.labels(stage=stage).observe(ms / 1e3)
