"""Tests of the lazy triplet / quadruplet losses against a hand-computed case."""

from __future__ import annotations

import pytest
import torch

from model_export.loss import (
    best_positive_distance,
    lazy_quadruplet_loss,
    lazy_triplet_loss,
    split_tuples,
)


def hand_case() -> tuple[torch.Tensor, ...]:
    """Two tuples in 2-D: the first active in both terms, the second far from every margin."""
    q = torch.tensor([[0.0, 0.0], [0.0, 0.0]])
    # squared distances to q: 1, 0.25 -> closest positive 0.25 (the hardest would be 1)
    pos = torch.tensor([[[1.0, 0.0], [0.0, 0.5]], [[0.1, 0.0], [0.0, 0.1]]])
    # first tuple: d(q, n) = 2, 0.25, 0.36; second: all 4
    neg = torch.tensor(
        [[[1.0, 1.0], [0.5, 0.0], [0.0, -0.6]], [[2.0, 0.0], [0.0, 2.0], [-2.0, 0.0]]]
    )
    # first tuple: d(o, n) = 0.25, 0.5, 2.21; second: o far from every negative
    other = torch.tensor([[1.0, 0.5], [10.0, 10.0]])
    return q, pos, neg, other


def test_closest_positive():
    q, pos, _, _ = hand_case()
    torch.testing.assert_close(best_positive_distance(q, pos), torch.tensor([0.25, 0.01]))


def test_lazy_triplet_hand_case():
    q, pos, neg, _ = hand_case()
    # tuple 1: max(0.5 + 0.25 - [2, 0.25, 0.36])+ = 0.5; tuple 2: 0; mean 0.25
    torch.testing.assert_close(lazy_triplet_loss(q, pos, neg), torch.tensor(0.25))
    torch.testing.assert_close(lazy_triplet_loss(q, pos, neg, margin=1.0), torch.tensor(0.5))


def test_lazy_quadruplet_hand_case():
    q, pos, neg, other = hand_case()
    # triplet term 0.25 (above) + other term: tuple 1 max(0.2 + 0.25 - [0.25, 0.5, 2.21])+ = 0.2,
    # tuple 2: 0 -> mean 0.1
    torch.testing.assert_close(lazy_quadruplet_loss(q, pos, neg, other), torch.tensor(0.35))


def test_gradient_reaches_only_the_active_terms():
    q, pos, neg, other = (t.clone().requires_grad_() for t in hand_case())
    lazy_quadruplet_loss(q, pos, neg, other).backward()
    assert pos.grad[0, 0].abs().sum() == 0  # not the closest positive
    assert pos.grad[0, 1].abs().sum() > 0
    assert neg.grad[0, 0].abs().sum() > 0  # the other negative's violating pair
    assert neg.grad[0, 1].abs().sum() > 0  # the query's hardest negative
    assert neg.grad[0, 2].abs().sum() == 0
    assert neg.grad[1].abs().sum() == 0 and other.grad[1].abs().sum() == 0


def test_split_tuples():
    d = torch.arange(2 * 12 * 3, dtype=torch.float32).view(24, 3)
    q, pos, neg, other = split_tuples(d, 2, 8)
    assert q.shape == (2, 3) and pos.shape == (2, 2, 3) and neg.shape == (2, 8, 3)
    torch.testing.assert_close(q[1], d[12])
    torch.testing.assert_close(pos[1, 0], d[13])
    torch.testing.assert_close(neg[0, -1], d[10])
    torch.testing.assert_close(other[1], d[23])
    q, pos, neg, none = split_tuples(d[:22], 2, 8, other_negative=False)
    assert none is None and q.shape == (2, 3)
    with pytest.raises(ValueError, match="B \\* 12"):
        split_tuples(d[:23], 2, 8)


def test_inbatch_quadruplet_matches_a_loop_over_queries() -> None:
    from model_export.loss import inbatch_lazy_quadruplet_loss

    torch.manual_seed(0)
    places, views = 4, 2
    desc = torch.nn.functional.normalize(torch.randn(places * views, 16), dim=1)
    got = inbatch_lazy_quadruplet_loss(desc, places, views, 0.5, 0.2)
    terms1, terms2 = [], []
    for i in range(places * views):
        a = i // views
        d = lambda x, y: float(((desc[x] - desc[y]) ** 2).sum())  # noqa: E731
        dp = min(d(i, j) for j in range(a * views, (a + 1) * views) if j != i)
        negs = [j for j in range(places * views) if j // views != a]
        terms1.append(max(max(0.0, 0.5 + dp - d(i, j)) for j in negs))
        o = ((a + 1) % places) * views
        negs2 = [j for j in negs if j // views != (a + 1) % places]
        terms2.append(max(max(0.0, 0.2 + dp - d(o, j)) for j in negs2))
    want = sum(terms1) / len(terms1) + sum(terms2) / len(terms2)
    assert abs(float(got) - want) < 1e-5
    with pytest.raises(ValueError):
        inbatch_lazy_quadruplet_loss(desc[:4], 2, 2)


def test_inbatch_contrastive_matches_a_loop_and_has_a_gradient_when_collapsed() -> None:
    import math

    from model_export.loss import inbatch_contrastive_loss

    torch.manual_seed(0)
    places, views, tau = 3, 3, 0.1
    desc = torch.nn.functional.normalize(torch.randn(places * views, 8), dim=1)
    got = float(inbatch_contrastive_loss(desc, places, views, tau))
    n, terms = places * views, []
    for i in range(n):
        sims = {j: float(desc[i] @ desc[j]) / tau for j in range(n) if j != i}
        log_z = math.log(sum(math.exp(v) for v in sims.values()))
        pos = [j for j in sims if j // views == i // views]
        terms.append(-sum(sims[j] - log_z for j in pos) / len(pos))
    assert abs(got - sum(terms) / n) < 1e-4
    # collapsed descriptors (every row equal up to 1e-3): loss = log(n - 1), gradient non-zero
    base = torch.nn.functional.normalize(torch.ones(1, 8), dim=1).repeat(n, 1)
    x = (base + 1e-3 * torch.randn(n, 8)).requires_grad_(True)
    loss = inbatch_contrastive_loss(torch.nn.functional.normalize(x, dim=1), places, views, tau)
    assert abs(loss.item() - math.log(n - 1)) < 0.05
    loss.backward()
    assert float(x.grad.abs().max()) > 1e-3
    # separated places, views of a place equal: its floor log(views - 1)
    sep = torch.eye(8)[:places].repeat_interleave(views, dim=0)
    assert abs(float(inbatch_contrastive_loss(sep, places, views, tau)) - math.log(2)) < 1e-3
    with pytest.raises(ValueError):
        inbatch_contrastive_loss(desc[:4], 3, 3)
