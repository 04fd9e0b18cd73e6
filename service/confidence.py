"""``confidence``: the probability that an answer's first match is the right place.

Logistic models over what the answer already knows (descriptor distance and margin, the first
match's overlap scores and RMSE), one per kind of answer (``GROUPS``: verified; aligned and not
verified; refused before alignment or ambiguous; verification not run). They are fitted per
model by ``pcan calibrate`` (``model_export/calibrate.py``: leave-one-run-out on the shared
Oxford submaps, a synthetic spinning-LiDAR town and generated garbage queries) and shipped
beside the model as
``confidence.json``; serving only evaluates them (numpy).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

CONFIDENCE_NAME = "confidence.json"

FEATURES = (
    "d1",  # descriptor distance of the nearest candidate
    "margin",  # second-nearest minus nearest descriptor distance
    "score",  # the first match's whole-query inlier fraction (0 when not aligned)
    "tight_score",  # its fraction within tight_m
    "overlap_score",  # its inlier fraction over the overlap
    "overlap_fraction",  # share of the query on the candidate's footprint
    "rmse_m",  # inlier RMSE (inlier_m when none)
)
# One logistic model per kind of answer, on the features that mean something there. Few: on the
# shared Oxford set 32 answers are aligned-not-verified (4 of them right) and 38 verified (all
# right). For the aligned group (d1, tight_score) beat all seven features: Brier 0.113 against
# 0.129 on the held-out Oxford answers, and garbage of a validation corpus (hostile seed 3,
# neither the fit's nor the tests') at 0.027 against 0.064. The query's
# ground share, tried there too, learned the town from Oxford (the town's scans have more ground
# and are rarely right unverified), not garbage from scans: left out.
GROUPS = {
    "verified": ("d1", "score", "tight_score"),
    "aligned": ("d1", "tight_score"),  # not_in_map, unknown: aligned, nothing verified
    "refused": ("d1", "margin"),  # unverifiable, ambiguous
    "descriptor": ("d1", "margin"),  # off, unavailable: verification did not run
}


def group_of(status: str) -> str:
    """The confidence model that answers for a verification status."""
    if status == "verified":
        return "verified"
    if status in ("not_in_map", "unknown"):
        return "aligned"
    if status in ("unverifiable", "ambiguous"):
        return "refused"
    return "descriptor"


@dataclass(frozen=True)
class Logistic:
    """p = sigmoid(b + w . (x - mean) / std)."""

    features: tuple[str, ...]
    mean: tuple[float, ...]
    std: tuple[float, ...]
    weights: tuple[float, ...]
    bias: float

    def predict(self, row: dict[str, float]) -> float:
        x = np.array([float(row[f]) for f in self.features])
        z = self.bias + float(np.dot(self.weights, (x - np.array(self.mean)) / np.array(self.std)))
        return 1.0 / (1.0 + math.exp(-max(min(z, 50.0), -50.0)))

    def as_dict(self) -> dict:
        return {
            "features": list(self.features),
            "mean": list(self.mean),
            "std": list(self.std),
            "weights": list(self.weights),
            "bias": self.bias,
        }

    @classmethod
    def from_dict(cls, d: dict) -> Logistic:
        n = len(d["features"])
        if not (len(d["mean"]) == len(d["std"]) == len(d["weights"]) == n):
            raise ValueError("confidence model: features, mean, std, weights differ in length")
        return cls(
            tuple(d["features"]),
            tuple(map(float, d["mean"])),
            tuple(float(s) if s > 0 else 1.0 for s in d["std"]),
            tuple(map(float, d["weights"])),
            float(d["bias"]),
        )


@dataclass(frozen=True)
class ConfidenceModel:
    groups: dict[str, Logistic]
    meta: dict

    def probability(self, row: dict[str, float], status: str) -> float:
        return self.groups[group_of(status)].predict(row)

    @classmethod
    def beside(cls, model_path: str | Path) -> ConfidenceModel | None:
        """The calibration shipped beside a model (``confidence.json`` in its folder), or None."""
        path = Path(model_path).parent / CONFIDENCE_NAME
        return cls.load(path) if path.is_file() else None

    @property
    def descriptor_gate(self) -> float | None:
        """The descriptor-distance gate the calibration was fitted with (None: not recorded)."""
        gate = self.meta.get("max_descriptor_distance")
        return None if gate is None else float(gate)

    @classmethod
    def load(cls, path: str | Path) -> ConfidenceModel:
        d = json.loads(Path(path).read_text())
        groups = {}
        for name, want in GROUPS.items():
            if name not in d.get("groups", {}):
                raise ValueError(f"{path}: no {name!r} model (pcan calibrate writes all four)")
            got = tuple(d["groups"][name]["features"])
            if got != want:
                raise ValueError(f"{path}: the {name} model's features are {got}, not {want}")
            groups[name] = Logistic.from_dict(d["groups"][name])
        return cls(groups, d.get("meta", {}))

    def as_dict(self) -> dict:
        return {"groups": {k: v.as_dict() for k, v in self.groups.items()}, "meta": self.meta}


def descriptor_gate(confidence: ConfidenceModel | None) -> float:
    """The descriptor gate that goes with a calibration: the one it was fitted with, else 1.0."""
    gate = confidence.descriptor_gate if confidence is not None else None
    return 1.0 if gate is None else gate


def feature_row(
    distances: list[float],
    status: str,
    first,
    inlier_m: float,
) -> dict[str, float]:
    """The confidence features of one answer. ``distances``: the descriptor distances of the
    candidates in descriptor order; ``first``: the first returned match's alignment."""
    d1 = distances[0] if distances else 2.0
    d2 = distances[1] if len(distances) > 1 else 2.0
    aligned = first is not None and status in ("verified", "not_in_map", "unknown")
    return {
        "d1": d1,
        "margin": d2 - d1,
        "score": first.score if aligned else 0.0,
        "tight_score": first.tight_score if aligned else 0.0,
        "overlap_score": first.overlap_score if aligned else 0.0,
        "overlap_fraction": first.overlap_fraction if aligned else 0.0,
        "rmse_m": (
            min(first.rmse_m, inlier_m) if aligned and math.isfinite(first.rmse_m) else inlier_m
        ),
    }
