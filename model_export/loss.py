"""Lazy triplet and lazy quadruplet losses of PointNetVLAD / PCAN (released-code definitions).

Distances are SQUARED L2 between descriptors; the positive term uses the CLOSEST positive (not the
hardest, a bug of popular ports); "lazy" = max over the negatives instead of their sum.
"""

from __future__ import annotations

import torch
from torch import Tensor

M1 = 0.5  # margin of the query-negative term
M2 = 0.2  # margin of the other-negative term


def _sq_dist(a: Tensor, b: Tensor) -> Tensor:
    """Squared L2 between a (B, D) and each row of b (B, M, D) -> (B, M)."""
    return ((b - a.unsqueeze(1)) ** 2).sum(dim=-1)


def best_positive_distance(query: Tensor, positives: Tensor) -> Tensor:
    """Squared distance to the closest positive: query (B, D), positives (B, P, D) -> (B,)."""
    return _sq_dist(query, positives).min(dim=1).values


def lazy_triplet_loss(
    query: Tensor, positives: Tensor, negatives: Tensor, margin: float = M1
) -> Tensor:
    """mean_B max_n [margin + d(q, p*) - d(q, n)]+ with query (B, D), (B, P, D), (B, Nn, D)."""
    d_pos = best_positive_distance(query, positives).unsqueeze(1)
    return torch.relu(margin + d_pos - _sq_dist(query, negatives)).max(dim=1).values.mean()


def lazy_quadruplet_loss(
    query: Tensor,
    positives: Tensor,
    negatives: Tensor,
    other_negative: Tensor,
    m1: float = M1,
    m2: float = M2,
) -> Tensor:
    """Lazy triplet + mean_B max_n [m2 + d(q, p*) - d(n*, n)]+; other_negative is (B, D)."""
    d_pos = best_positive_distance(query, positives).unsqueeze(1)
    triplet = torch.relu(m1 + d_pos - _sq_dist(query, negatives)).max(dim=1).values.mean()
    second = torch.relu(m2 + d_pos - _sq_dist(other_negative, negatives)).max(dim=1).values.mean()
    return triplet + second


def split_tuples(
    descriptors: Tensor, num_positives: int, num_negatives: int, other_negative: bool = True
) -> tuple[Tensor, Tensor, Tensor, Tensor | None]:
    """(B * T, D) laid out per tuple as [q, P pos, Nn neg, (other)] -> q, pos, neg, other."""
    T = 1 + num_positives + num_negatives + int(other_negative)
    if descriptors.dim() != 2 or descriptors.shape[0] % T:
        raise ValueError(f"descriptors must be (B * {T}, D), got {tuple(descriptors.shape)}")
    x = descriptors.view(-1, T, descriptors.shape[1])
    q = x[:, 0]
    pos = x[:, 1 : 1 + num_positives]
    neg = x[:, 1 + num_positives : 1 + num_positives + num_negatives]
    other = x[:, -1] if other_negative else None
    return q, pos, neg, other


def inbatch_lazy_quadruplet_loss(
    descriptors: Tensor, places: int, views: int, m1: float = M1, m2: float = M2
) -> Tensor:
    """Every cloud of a place-major batch (places * views, D) is a query.

    For the cloud of place a: positives = the other views of a (closest one used), negatives =
    every cloud of the other places, "other negative" = view 0 of place (a + 1) mod places, whose
    own place is left out of the second term's negatives. Needs places >= 3 and views >= 2.
    This reuses one forward pass for places * views lazy-quadruplet terms (CPU training budget).
    """
    if places < 3 or views < 2 or descriptors.shape[0] != places * views:
        raise ValueError(f"need (places>=3 * views>=2, D), got {tuple(descriptors.shape)}")
    n = descriptors.shape[0]
    d = torch.cdist(descriptors, descriptors).pow(2)  # (n, n) squared L2
    place = torch.arange(n, device=descriptors.device) // views
    same = place[:, None] == place[None, :]
    eye = torch.eye(n, dtype=torch.bool, device=descriptors.device)
    big = torch.finfo(d.dtype).max
    d_pos = d.masked_fill(~same | eye, big).min(dim=1).values  # (n,)
    triplet = torch.relu(m1 + d_pos[:, None] - d).masked_fill(same, 0).max(dim=1).values
    other_place = (place + 1) % places
    other_idx = other_place * views  # view 0 of the next place
    d_other = d[other_idx]  # (n, n): distance of each query's other negative to every cloud
    excluded = same | (place[None, :] == other_place[:, None])
    second = torch.relu(m2 + d_pos[:, None] - d_other).masked_fill(excluded, 0).max(dim=1).values
    return triplet.mean() + second.mean()


def inbatch_contrastive_loss(
    descriptors: Tensor, places: int, views: int, temperature: float = 0.1
) -> Tensor:
    """Supervised contrastive (multi-positive InfoNCE) loss of a place-major batch.

    descriptors (places * views, D), unit rows. For anchor i: positives = the other views of
    its place, the denominator = every other cloud. Unlike the margins of the lazy losses this is
    scale-free: it ranks cosine similarities, so it has a gradient even when the untrained
    descriptors are collapsed (their spread is 25x below the quadruplet margins, LEARNING.md).
    """
    if places < 2 or views < 2 or descriptors.shape[0] != places * views:
        raise ValueError(f"need (places>=2 * views>=2, D), got {tuple(descriptors.shape)}")
    if not temperature > 0:
        raise ValueError(f"temperature must be > 0, got {temperature}")
    n = descriptors.shape[0]
    logits = descriptors @ descriptors.T / temperature
    eye = torch.eye(n, dtype=torch.bool, device=descriptors.device)
    logits = logits.masked_fill(eye, float("-inf"))
    place = torch.arange(n, device=descriptors.device) // views
    same = (place[:, None] == place[None, :]) & ~eye
    log_prob = logits - torch.logsumexp(logits, dim=1, keepdim=True)
    return -(log_prob.masked_fill(~same, 0).sum(dim=1) / same.sum(dim=1)).mean()
