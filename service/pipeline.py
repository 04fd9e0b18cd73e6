"""The data plane, free of HTTP: bytes -> cloud -> prepared submap -> descriptor -> matches.

Every stage is a plain object built from settings; the API layer only parses requests and
renders answers. Stage timings are measured here so /v1/query and /metrics report the same.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal, Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from service.confidence import ConfidenceModel, feature_row
from service.errors import InvalidInput, ModelMismatch, PcanError
from service.index.catalog import Filters, SubmapRecord, SubmapWrite
from service.index.map_index import MapIndex, ModelSwitched
from service.model.engine import Engine
from service.pointcloud.formats import Cloud, read_cloud
from service.pointcloud.grouping import group_batch
from service.pointcloud.preprocess import Prepared, PreprocessParams, preprocess
from service.pointcloud.quality import QueryQuality, gate, measure
from service.pointcloud.registration import (
    Alignment,
    CandidateCache,
    PreparedCloud,
    QueryFrame,
    VerifyParams,
)

AttentionMode = Literal["none", "points", "input"]
VerifyMode = Literal["auto", "on", "off"]
log = logging.getLogger(__name__)
T = TypeVar("T")
SWITCH_WAIT_S = 30.0  # a query embedded before a switch waits this long for its end
STAGES = ("decode", "preprocess", "grouping", "model", "search", "verify")


class Cancelled(PcanError):
    """Work stopped at a stage boundary: its deadline passed or its client went away."""

    type = "timeout"
    title = "Request timed out"
    status = 504

    def __init__(self, detail: str, *, reason: str, stage: str, done: tuple[str, ...]) -> None:
        super().__init__(detail)
        self.reason = reason  # "timeout" or "disconnect"
        self.stage = stage  # the stage that did not start
        self.done = done  # the stages that ran
        if reason == "disconnect":
            self.type, self.title, self.status = "client-closed", "Client closed request", 499


class CancelToken:
    """A deadline (``time.monotonic()``) plus a flag other threads may set; checked between stages.

    The request's event loop cancels it (timeout, client gone); the worker thread only reads it,
    so a plain attribute is enough (one store, one load under the GIL).
    """

    def __init__(self, deadline: float | None = None) -> None:
        self.deadline = deadline
        self.reason: str | None = None
        self.done: list[str] = []  # stages that ran, in order (what a cancel saved is the rest)

    def cancel(self, reason: str) -> None:
        if self.reason is None:
            self.reason = reason

    def remaining(self) -> float:
        return float("inf") if self.deadline is None else self.deadline - time.monotonic()

    @property
    def stopped(self) -> str | None:
        """Why the work should stop now (None: go on)."""
        if self.reason is None and self.remaining() <= 0:
            self.reason = "timeout"
        return self.reason

    def check(self, stage: str) -> None:
        """Raise ``Cancelled`` instead of starting ``stage`` when the work should stop."""
        reason = self.stopped
        if reason is not None:
            what = "the client went away" if reason == "disconnect" else "the deadline passed"
            raise Cancelled(
                f"stopped before {stage}: {what}", reason=reason, stage=stage, done=tuple(self.done)
            )
        self.done.append(stage)


def metric_points(cloud: Cloud, prep: Prepared) -> NDArray[np.float32] | None:
    """(num_points, 3) kept points in the upload's own frame (metres): what verification aligns
    and what ingest stores beside the normalised cloud. None for a pass-through (already
    normalised) cloud, which has no metric frame."""
    if prep.was_prepared:
        return None
    return np.ascontiguousarray(cloud.xyz[prep.kept_index, :3], np.float32)


@dataclass
class Embedded:
    cloud: Cloud
    prepared: Prepared
    descriptor: NDArray[np.float32]  # (D,)
    attention: NDArray[np.float32]  # (num_points,)
    timings_ms: dict[str, float] = field(default_factory=dict)

    def metric_points(self) -> NDArray[np.float32] | None:
        """The kept points in metres (``metric_points``), or None for a pass-through cloud."""
        return metric_points(self.cloud, self.prepared)


@dataclass
class Verification:
    """What geometric verification said about a query's top candidates."""

    # verified | not_in_map | unknown | ambiguous | unverifiable | off | unavailable
    status: str
    checked: int = 0  # candidates aligned
    verified: int = 0
    top: int = 0  # candidates asked for
    min_score: float = 0.0
    detail: str | None = None
    # one entry per returned match, in the returned order: an Alignment, or None = not checked
    # or unknown (no metric cloud stored for that submap)
    alignments: list[Alignment | None] = field(default_factory=list)
    unknown: list[bool] = field(default_factory=list)
    quality: QueryQuality | None = None
    confidence: float | None = None  # P(first match is the right place); None: no model


def decide(
    results: list[Alignment | None],
    positions: list[tuple[float, float] | None],
    extent_m: float,
) -> tuple[list[int], str, list[Alignment | None], str | None]:
    """The verdict on aligned candidates (in descriptor order) -> (new order, status,
    alignments as answered, detail).

    Verified candidates move to the front by score, the rest keep their descriptor order; when
    nothing verifies the descriptor's order is kept. Two verified candidates whose map positions
    lie farther apart than the query's extent cannot both be right: ``ambiguous``, nothing is
    verified and the descriptor's order is kept.
    """
    n = len(results)
    ok = [i for i, r in enumerate(results) if r is not None and r.verified]
    detail = None
    if len(ok) > 1:
        placed = [(i, positions[i]) for i in ok if positions[i] is not None]
        far = max(
            (
                (math.hypot(a[0] - b[0], a[1] - b[1]), i, j)
                for k, (i, a) in enumerate(placed)
                for j, b in placed[k + 1 :]
            ),
            default=None,
        )
        if far is not None and far[0] > extent_m:
            detail = (
                f"candidates {far[1] + 1} and {far[2] + 1} both verified but lie {far[0]:.0f} m "
                f"apart, more than the query's {extent_m:.0f} m extent: they cannot both be right"
            )
            results = [None if r is None else replace(r, verified=False) for r in results]
            return list(range(n)), "ambiguous", results, detail
    order = sorted(
        range(n),
        key=lambda i: (
            0 if i in ok else 1,
            -results[i].score if i in ok else 0.0,
            i,
        ),
    )
    checked = sum(r is not None for r in results)
    if ok:
        status = "verified"
    elif checked == n and n:
        status = "not_in_map"  # every candidate was aligned and none verified
    else:
        status = "unknown"  # some candidates have no metric cloud (or no candidates)
        if n:
            detail = f"{n - checked} of {n} candidates have no metric cloud"
    return order, status, [results[i] for i in order], detail


@dataclass(frozen=True)
class GlobalPose:
    """The query sensor's pose in the map frame: ``matrix`` (4, 4) float64, p_map = matrix @
    p_query = T_map_submap @ T_submap_query, through submap ``via`` (the first match)."""

    matrix: NDArray[np.float64]
    frame: str
    via: str
    alignment: Alignment

    def covariance(self) -> NDArray[np.float64] | None:
        """The alignment's 6x6 covariance (``Alignment.covariance``), on the query side."""
        return self.alignment.covariance()

    def sigmas(self) -> tuple[float | None, float | None]:
        """(translation sigma in metres: the largest eigenvalue's root; heading sigma in
        degrees: the rotation block turned into the map frame, its z), None without one."""
        cov = self.covariance()
        if cov is None:
            return None, None
        sigma_t = math.sqrt(max(float(np.linalg.eigvalsh(cov[3:, 3:]).max()), 0.0))
        R = self.matrix[:3, :3]
        sigma_yaw = math.degrees(math.sqrt(max(float((R @ cov[:3, :3] @ R.T)[2, 2]), 0.0)))
        return sigma_t, sigma_yaw


def relocalize(
    matches: Sequence[tuple[SubmapRecord, float]], ver: Verification, frame_of: Callable[[str], str]
) -> tuple[GlobalPose | None, str | None]:
    """The global pose where the first match verified and its submap has a pose with
    orientation -> (pose, None); else (None, why)."""
    if not matches:
        return None, "the map gave no match"
    if ver.status == "off":
        return None, "verification is off"
    rec, a = matches[0][0], ver.alignments[0] if ver.alignments else None
    if ver.status != "verified" or a is None or not a.verified:
        return None, f"the first match is not verified (verification {ver.status})"
    if rec.pose is None:
        return None, f"submap {rec.id!r} has no pose in its map (its source gave none)"
    if not rec.pose.orientation:
        return None, f"submap {rec.id!r} has a position but no orientation"
    return GlobalPose(rec.pose.array @ a.transform, frame_of(rec.map), rec.id, a), None


@dataclass
class QueryResult:
    embedded: Embedded
    matches: list[tuple[SubmapRecord, float]]  # (record, L2 descriptor distance), best first
    timings_ms: dict[str, float]
    verification: Verification = field(default_factory=lambda: Verification("off"))
    descriptor_ranks: list[int] = field(default_factory=list)  # 1-based, before re-ranking
    # metres from the position prior to each match (None: no prior, or no stored position)
    distances_m: list[float | None] = field(default_factory=list)
    global_pose: GlobalPose | None = None
    global_pose_reason: str | None = "not computed"


class Observer(Protocol):
    """What watches the data path (the service's Prometheus metrics; a bench or a CLI may pass
    its own): each request's stage timings, and each answer."""

    def stages(self, timings_ms: dict[str, float]) -> None: ...

    def answered(self, kind: Literal["query", "ingest"]) -> None: ...


def prior_distances(
    matches: Sequence[tuple[SubmapRecord, float]], near: tuple[float, float, float] | None
) -> list[float | None]:
    """Metres from the prior's (northing, easting) to each match; None where not known."""
    out: list[float | None] = []
    for rec, _d in matches:
        known = near is not None and rec.northing is not None and rec.easting is not None
        out.append(math.hypot(rec.northing - near[0], rec.easting - near[1]) if known else None)
    return out


@dataclass(frozen=True)
class Serving:
    """What answers a request: the model, its calibrated confidence and the verification
    parameters (whose descriptor gate may come from that calibration). An online rollout swaps
    it whole (``Pipeline.switch``); a request reads it once and uses that one throughout."""

    engine: Engine
    confidence: ConfidenceModel | None
    verify_params: VerifyParams

    @property
    def model_sha(self) -> str:
        return self.engine.sha


class Pipeline:
    """Decode, preprocess, embed and search, with per-stage timings."""

    def __init__(
        self,
        engine: Engine,
        index: MapIndex,
        preprocess_params: PreprocessParams,
        *,
        max_points: int = 2_000_000,
        seed: int = 0,
        verify_params: VerifyParams | None = None,
        confidence: ConfidenceModel | None = None,
        gate_follows_model: bool = False,
    ) -> None:
        self.serving = Serving(engine, confidence, verify_params or VerifyParams())
        # the descriptor gate came from the model's calibration (not from settings): a rollout
        # to another model takes that model's
        self.gate_follows_model = gate_follows_model
        self.index = index
        self.preprocess_params = preprocess_params
        self.max_points = max_points
        self.seed = seed
        self.candidates = CandidateCache()  # candidates prepared for GICP, across queries
        self.observer: Observer | None = None  # stage timings and answers (the metrics)

    # one attribute, swapped whole: these read (and, for tests and tools, replace) its parts
    @property
    def engine(self) -> Engine:
        return self.serving.engine

    @engine.setter
    def engine(self, engine: Engine) -> None:
        self.serving = replace(self.serving, engine=engine)

    @property
    def confidence(self) -> ConfidenceModel | None:
        return self.serving.confidence

    @confidence.setter
    def confidence(self, confidence: ConfidenceModel | None) -> None:
        self.serving = replace(self.serving, confidence=confidence)

    @property
    def verify_params(self) -> VerifyParams:
        return self.serving.verify_params

    @verify_params.setter
    def verify_params(self, params: VerifyParams) -> None:
        self.serving = replace(self.serving, verify_params=params)

    def switch(self, serving: Serving) -> None:
        """Serve ``serving`` from the next request on (one assignment: atomic for readers)."""
        self.serving = serving

    def _with_serving(self, attempt: Callable[[Serving], T], what: str) -> T:
        """``attempt(serving)`` with the serving snapshot; when an online rollout switched the
        model meanwhile (the index refuses the old model's descriptors), again with the new one.
        The one retry of a switch, for writes and queries alike."""
        for _attempt in range(3):
            serving = self.serving
            try:
                return attempt(serving)
            except ModelSwitched:  # the index switched: the serving follows under its lock
                lock = getattr(self.index, "lock", None)
                if lock is not None and lock.acquire(timeout=SWITCH_WAIT_S):
                    lock.release()  # the switch that holds it is done
            except ModelMismatch:
                if self.serving is serving:
                    # a shared catalog that another replica's rollout switched refuses the old
                    # model's descriptors: follow the switch here, then embed again
                    coordinator = getattr(self.index, "coordinator", None)
                    if coordinator is not None:
                        coordinator.follow()
                    if self.serving is serving:
                        raise
            log.info("the model switched during a %s: embedding it again", what)
        raise ModelMismatch(f"the model switched three times during one {what}", field="model_sha")

    def embed_bytes(
        self,
        data: bytes,
        fmt: str | None,
        *,
        filename: str | None = None,
        prepared: bool | None = None,
        cancel: CancelToken | None = None,
    ) -> Embedded:
        """Bytes of one uploaded cloud -> descriptor and attention."""
        # 1-2. decode, preprocess (crop, ground, downsample, normalise) or pass through
        cloud, prep, timings = self.prepare_bytes(
            data, fmt, filename=filename, prepared=prepared, cancel=cancel
        )
        # 3-4. grouping + model
        descs, atts, t_model = self.embed_prepared(prep.points[None], cancel=cancel)
        timings.update(t_model)
        return Embedded(
            cloud=cloud,
            prepared=prep,
            descriptor=descs[0],
            attention=atts[0],
            timings_ms=timings,
        )

    def prepare_bytes(
        self,
        data: bytes,
        fmt: str | None,
        *,
        filename: str | None = None,
        prepared: bool | None = None,
        cancel: CancelToken | None = None,
    ) -> tuple[Cloud, Prepared, dict[str, float]]:
        """Decode + preprocess one upload (no model)."""
        check = cancel.check if cancel is not None else _go_on
        check("decode")
        t0 = time.perf_counter()
        cloud = read_cloud(data, fmt, filename=filename, max_points=self.max_points)
        t1 = time.perf_counter()
        check("preprocess")
        prep = preprocess(cloud.xyz, self.preprocess_params, seed=self.seed, prepared=prepared)
        if cloud.dropped_nan:  # the answer says how many missing returns were left out
            prep.stats["dropped_nan_points"] = cloud.dropped_nan
        t2 = time.perf_counter()
        return cloud, prep, {"decode": (t1 - t0) * 1e3, "preprocess": (t2 - t1) * 1e3}

    def embed_prepared(
        self,
        clouds: NDArray[np.float32],
        *,
        cancel: CancelToken | None = None,
        engine: Engine | None = None,
    ) -> tuple[NDArray, NDArray, dict]:
        """Prepared submaps (B, N, 3) -> descriptors (B, D), attention (B, N), timings: each
        batch of the engine's size is grouped (ball queries and neighbourhoods, numpy), then run
        by the model; a cancel token is checked before each step."""
        engine = engine or self.engine
        check = cancel.check if cancel is not None else _go_on
        descs, atts = [], []
        t = {"grouping": 0.0, "model": 0.0}
        for batch in engine.batches(clouds):
            check("grouping")
            t0 = time.perf_counter()
            feeds = group_batch(batch, engine.grouping)
            t1 = time.perf_counter()
            check("model")
            desc, att = engine.run(feeds)
            t["grouping"] += (t1 - t0) * 1e3
            t["model"] += (time.perf_counter() - t1) * 1e3
            descs.append(desc)
            atts.append(att)
        f32 = np.float32
        return (
            np.concatenate(descs).astype(f32, copy=False),
            np.concatenate(atts).astype(f32, copy=False),
            t,
        )

    def store_embedded(
        self,
        clouds: NDArray[np.float32],
        items: Sequence[SubmapWrite],
        *,
        upsert: bool = False,
    ) -> tuple[list[SubmapRecord], dict[str, float]]:
        """Embed prepared submaps (B, N, 3) and store ``items`` (catalog items, one per cloud,
        without descriptor and model sha: ``service.ingest.catalog_item``) with their
        descriptors in one transaction -> (records, model timings); the one write path of a
        computed descriptor.

        An online model rollout (``service/rollout.py``) may switch the model between the embed
        and the commit: the index then refuses the old model's descriptors, and they are
        computed again with the model now serving, so no write is lost to a switch.
        """

        def attempt(serving: Serving) -> tuple[list[SubmapRecord], dict[str, float]]:
            descs, _att, timings = self.embed_prepared(clouds, engine=serving.engine)
            sha = serving.model_sha
            full = [item.embedded(desc, sha) for item, desc in zip(items, descs, strict=True)]
            return self.index.add_many(full, upsert=upsert), timings

        return self._with_serving(attempt, "write")

    def query(
        self,
        data: bytes,
        fmt: str | None,
        *,
        filename: str | None = None,
        prepared: bool | None = None,
        top_k: int = 5,
        near: tuple[float, float, float] | None = None,
        where: Filters | None = None,
        cancel: CancelToken | None = None,
        verify: VerifyMode = "off",
        verify_top: int = 5,
    ) -> QueryResult:
        """Embed an uploaded cloud, search the map and verify the top candidates geometrically.

        With ``cancel``, the token is checked before each stage (decode, preprocess, grouping,
        model, search) and before each verified candidate: a query whose deadline passed or
        whose client left raises ``Cancelled`` instead of running the rest (a stage already
        running is not interrupted).
        """
        cloud, prep, timings = self.prepare_bytes(
            data, fmt, filename=filename, prepared=prepared, cancel=cancel
        )
        emb, matches, t_search = self._embed_and_search(
            cloud, prep, timings, top_k, verify, verify_top, near, where, cancel
        )
        query_metric = emb.metric_points()
        if verify == "on" and query_metric is None:
            raise InvalidInput(
                "verify=on needs a cloud in metres: this one was passed through as an already "
                "normalised (prepared) submap, which has no metric frame; send the raw scan or "
                "use verify=auto",
                field="verify",
            )
        check = cancel.check if cancel is not None else _go_on
        timings = dict(emb.timings_ms)
        timings["search"] = t_search
        params = self.verify_params
        t_verify = time.perf_counter()  # the query's quality counts as verification time
        quality = measure(emb.prepared, query_metric, params.min_axis_m)
        distances = [d for _, d in matches]
        # 6. verify: align the query onto each candidate's metric cloud, re-rank
        ver, order, aligned = self._verification(
            query_metric, quality, matches, distances, verify, verify_top, check
        )
        matches = [matches[i] for i in order]
        ranks = [i + 1 for i in order]
        if aligned:
            timings["verify"] = (time.perf_counter() - t_verify) * 1e3
        ver.quality = quality
        ver.confidence = self.answer_confidence(distances, ver)
        ver.alignments = ver.alignments[:top_k]
        ver.unknown = ver.unknown[:top_k]
        where_am_i, why_not = relocalize(matches, ver, self.index.map_frame)
        if self.observer is not None:
            self.observer.stages(timings)
            self.observer.answered("query")
        return QueryResult(
            embedded=emb,
            matches=matches[:top_k],
            distances_m=prior_distances(matches[:top_k], near),
            timings_ms=timings,
            verification=ver,
            descriptor_ranks=ranks[:top_k],
            global_pose=where_am_i,
            global_pose_reason=why_not,
        )

    def _embed_and_search(
        self, cloud, prep, timings, top_k, verify, verify_top, near, where, cancel
    ) -> tuple[Embedded, list[tuple[SubmapRecord, float]], float]:
        """3-5. grouping + model + search with one model: a query embedded by a model that an
        online rollout retired meanwhile is embedded again by the new one."""
        check = cancel.check if cancel is not None else _go_on

        def attempt(serving: Serving) -> tuple[Embedded, list[tuple[SubmapRecord, float]], float]:
            descs, atts, t_model = self.embed_prepared(
                prep.points[None], cancel=cancel, engine=serving.engine
            )
            emb = Embedded(cloud, prep, descs[0], atts[0], {**timings, **t_model})
            check("search")
            t0 = time.perf_counter()
            # 5. search (optionally restricted to submaps near a position prior); verification
            # looks at verify_top candidates even when fewer are returned
            want = max(top_k, verify_top) if verify != "off" else top_k
            matches = self.index.search(
                emb.descriptor[None], want, near=near, where=where, model_sha=serving.model_sha
            )[0]
            return emb, matches, (time.perf_counter() - t0) * 1e3

        return self._with_serving(attempt, "query")

    def _verification(
        self,
        query_metric: NDArray[np.float32] | None,
        quality: QueryQuality,
        matches: list[tuple[SubmapRecord, float]],
        distances: list[float],
        verify: VerifyMode,
        verify_top: int,
        check: Callable[[str], None],
    ) -> tuple[Verification, list[int], bool]:
        """(what verification found, the new order of the matches, whether candidates were
        aligned): none asked, no metric frame, a query the gates refuse, or the top candidates
        aligned and re-ranked."""
        params = self.verify_params
        keep = list(range(len(matches)))
        if verify == "off":
            return Verification("off"), keep, False
        if query_metric is None:
            detail = "the query was a pass-through cloud with no metric frame"
            return (
                Verification(
                    "unavailable", top=verify_top, min_score=params.min_score, detail=detail
                ),
                keep,
                False,
            )
        if reason := gate(quality, distances[0] if distances else None, params):
            return (
                Verification(
                    "unverifiable", top=verify_top, min_score=params.min_score, detail=reason
                ),
                keep,
                False,
            )
        extent = quality.extent_m[0] if quality.extent_m else 0.0
        order, ver = self._verify(query_metric, matches, verify_top, extent, check)
        return ver, order, True

    def _verify(
        self,
        query_metric: NDArray[np.float32],
        matches: list[tuple[SubmapRecord, float]],
        top: int,
        extent_m: float,
        check,
    ) -> tuple[list[int], Verification]:
        """Verify the first ``top`` matches -> (new order of every match, what was found), as
        ``decide`` orders them; ``extent_m``: the query's largest principal extent."""
        params = self.verify_params
        head, tail = matches[:top], matches[top:]
        cached = self.candidates.get([(rec.int_id, rec.updated_at) for rec, _ in head])
        missing = [rec.int_id for rec, _ in head if (rec.int_id, rec.updated_at) not in cached]
        clouds = self.index.metric_clouds_for(missing) if missing else {}
        frame = QueryFrame(query_metric, params)
        results: list[Alignment | None] = []
        for rec, _d in head:
            check("verify")
            key = (rec.int_id, rec.updated_at)
            cand = cached.get(key)
            if cand is None and rec.int_id in clouds:
                cand = PreparedCloud(clouds[rec.int_id], params)
                self.candidates.put(key, cand)
            results.append(None if cand is None else frame.verify(cand))
        positions = [
            None if rec.northing is None or rec.easting is None else (rec.northing, rec.easting)
            for rec, _ in head
        ]
        order, status, answered, detail = decide(results, positions, extent_m)
        ver = Verification(
            status,
            checked=sum(r is not None for r in results),
            verified=sum(r is not None and r.verified for r in answered),
            top=top,
            min_score=params.min_score,
            detail=detail,
            alignments=answered + [None] * len(tail),
            unknown=[results[i] is None for i in order] + [False] * len(tail),
        )
        return order + list(range(len(head), len(head) + len(tail))), ver

    def answer_confidence(self, distances: list[float], ver: Verification) -> float | None:
        """P(the first match is the right place) by the calibrated model (None without one or
        without matches). ``distances``: the candidates' descriptor distances, nearest first."""
        if self.confidence is None or not distances:
            return None
        first = ver.alignments[0] if ver.alignments else None
        row = feature_row(distances, ver.status, first, self.verify_params.inlier_m)
        return round(self.confidence.probability(row, ver.status), 4)


def _go_on(stage: str) -> None:
    """The check of work that cannot be cancelled."""


def attention_for(emb: Embedded, mode: AttentionMode) -> dict | None:
    """The attention payload of an answer: per kept point (with coordinates) or per input point."""
    if mode == "none":
        return None
    if mode == "points":
        return {
            "mode": "points",
            "count": int(emb.attention.shape[0]),
            "values": np.round(emb.attention, 5).tolist(),
            "points": np.round(emb.prepared.points, 5).tolist(),
            "input_index": emb.prepared.kept_index.tolist(),
        }
    if mode == "input":
        per_input = emb.attention[emb.prepared.input_to_kept]
        return {
            "mode": "input",
            "count": int(per_input.shape[0]),
            "values": np.round(per_input, 5).tolist(),
        }
    raise InvalidInput(f"attention must be none, points or input, not {mode!r}", field="attention")
