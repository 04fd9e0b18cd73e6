"""``confidence``: the probability that an answer's first match is the right place.

A logistic model over what the answer already knows (descriptor distance and margin, the first
match's overlap scores and RMSE, the verification status). It is fitted per model by
``pcan calibrate`` (``model_export/calibrate.py``: leave-one-run-out on the shared Oxford
submaps plus generated garbage queries) and shipped beside the model as ``confidence.json``;
serving only evaluates it (numpy). Two models: ``verify`` where verification ran or refused the
query, ``descriptor`` where it did not (``off``, ``unavailable``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

CONFIDENCE_NAME = "confidence.json"

VERIFY_FEATURES = (
    "d1",  # descriptor distance of the first match
    "margin",  # second-nearest minus nearest descriptor distance
    "verified",  # 1 when the status is verified
    "score",  # the first match's whole-query inlier fraction (0 when not aligned)
    "overlap_score",  # its inlier fraction over the overlap
    "overlap_fraction",  # share of the query on the candidate's footprint
    "rmse_m",  # inlier RMSE (inlier_m when none)
    "ambiguous",  # 1 when verified candidates disagree on the place
    "unverifiable",  # 1 when the query was refused before alignment
)
DESCRIPTOR_FEATURES = ("d1", "margin")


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
    verify: Logistic
    descriptor: Logistic
    meta: dict

    def probability(self, row: dict[str, float], *, verification_ran: bool) -> float:
        model = self.verify if verification_ran else self.descriptor
        return model.predict(row)

    @classmethod
    def load(cls, path: str | Path) -> ConfidenceModel:
        d = json.loads(Path(path).read_text())
        for name, want in (("verify", VERIFY_FEATURES), ("descriptor", DESCRIPTOR_FEATURES)):
            got = tuple(d[name]["features"])
            if got != want:
                raise ValueError(f"{path}: the {name} model's features are {got}, not {want}")
        return cls(
            Logistic.from_dict(d["verify"]),
            Logistic.from_dict(d["descriptor"]),
            d.get("meta", {}),
        )

    def as_dict(self) -> dict:
        return {
            "verify": self.verify.as_dict(),
            "descriptor": self.descriptor.as_dict(),
            "meta": self.meta,
        }


def feature_row(
    distances: list[float],
    status: str,
    first,  # noqa: ANN001 - the first match's Alignment, or None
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
        "verified": float(status == "verified"),
        "score": first.score if aligned else 0.0,
        "overlap_score": first.overlap_score if aligned else 0.0,
        "overlap_fraction": first.overlap_fraction if aligned else 0.0,
        "rmse_m": (
            min(first.rmse_m, inlier_m) if aligned and math.isfinite(first.rmse_m) else inlier_m
        ),
        "ambiguous": float(status == "ambiguous"),
        "unverifiable": float(status == "unverifiable"),
    }
