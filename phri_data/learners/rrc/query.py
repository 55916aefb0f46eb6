"""Which comparison to ask: expected information gain, volume removal, or at random.

Candidates are M trajectories with features Φ (M, F); a query is a pair (i, j), i < j, of
candidates whose features differ. For the belief b over the support Θ (G, F) and
p_k = P(A | θ_k) (`likelihood.preference_probability`), P̄ = Σ_k b_k p_k:

* ``info-gain``: the mutual information between the answer and θ,
  I = H(P̄) − Σ_k b_k H(p_k) (binary entropies, nats) (Bıyık, Palan, Landolfi, Losey & Sadigh,
  "Asking easy questions: a user-friendly approach to active reward learning", CoRL 2019;
  APReL's ``mutual_information`` is the same quantity over belief samples, in bits);
* ``volume-removal``: the expected removed volume 1 − Σ_answers P̄(answer)² = 2 P̄ (1 − P̄)
  (Sadigh, Dragan, Sastry & Seshia, "Active preference-based learning of reward functions",
  RSS 2017). It is largest for answers no θ can predict, the flaw Bıyık et al. 2019 point out;
  pairs with equal features are excluded, which removes its trivial maximiser;
* ``random``: a uniformly drawn pair (the baseline).

The best pair is the first maximiser in (i, j) order, so a choice is reproducible.
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numpy.typing import NDArray

from phri_data.learners.base import Array, LearnerContext
from phri_data.learners.rrc.likelihood import preference_probability
from phri_data.planning.trajectory import Trajectory

QUERY_RULES: Final = ("info-gain", "volume-removal", "random")
"""Comparison selection rules (module doc)."""
SAME_FEATURES: Final = 1e-12
"""Pairs whose features differ by at most this (max norm, feature units) are not asked."""


def candidate_pairs(phi_candidates: Array) -> NDArray[np.int64]:
    """(P, 2) index pairs i < j of candidates (M, F) whose features differ."""
    i, j = np.triu_indices(len(phi_candidates), k=1)
    gap = np.max(np.abs(phi_candidates[i] - phi_candidates[j]), axis=1)
    keep = gap > SAME_FEATURES
    return np.asarray(np.stack([i[keep], j[keep]], axis=1), dtype=np.int64)


def _binary_entropy(p: Array) -> Array:
    q = np.clip(p, 1e-300, 1.0)
    r = np.clip(1.0 - p, 1e-300, 1.0)
    return np.asarray(-(p * np.log(q) + (1.0 - p) * np.log(r)))


def information_gain(weights: Array, p_a: Array) -> Array:
    """(P,) nats: I(answer; θ) for belief weights (G,) and P(A | θ_k) p_a (G, P)."""
    mean = weights @ p_a
    return np.asarray(_binary_entropy(mean) - weights @ _binary_entropy(p_a))


def volume_removal(weights: Array, p_a: Array) -> Array:
    """(P,): expected removed volume 2 P̄ (1 − P̄) for weights (G,), p_a (G, P)."""
    mean = weights @ p_a
    return np.asarray(2.0 * mean * (1.0 - mean))


def select_pair(
    weights: Array,
    support: Array,
    phi_candidates: Array,
    beta: float,
    rule: str,
    rng: np.random.Generator,
) -> tuple[int, int, str] | None:
    """(i, j, query kind "active" | "random") of the pair to ask, or None when no two
    candidates differ. weights (G,) over support (G, F); rng is drawn from by ``random``
    only."""
    pairs = candidate_pairs(phi_candidates)
    if len(pairs) == 0:
        return None
    if rule == "random":
        i, j = pairs[int(rng.integers(len(pairs)))]
        return int(i), int(j), "random"
    p_a = np.stack(
        [
            preference_probability(support, phi_candidates[i], phi_candidates[j], beta)
            for i, j in pairs
        ],
        axis=1,
    )
    score = information_gain(weights, p_a) if rule == "info-gain" else volume_removal(weights, p_a)
    i, j = pairs[int(np.argmax(score))]
    return int(i), int(j), "active"


def candidate_indices(weights: Array, n_candidates: int, rng: np.random.Generator) -> list[int]:
    """Grid indices of the candidates: the most probable point of weights (G,), then
    n_candidates − 1 others drawn without replacement ∝ weights (sorted)."""
    best = int(np.argmax(weights))
    others = np.delete(np.arange(len(weights)), best)
    n_draw = min(n_candidates - 1, len(others))
    if n_draw == 0:
        return [best]
    p = np.delete(weights, best)
    drawn = rng.choice(others, size=n_draw, replace=False, p=p / np.sum(p))
    return [best, *sorted(int(k) for k in drawn)]


class CandidatePlans:
    """Whole-task plans from the start under grid points, and their Φ, each planned once
    (the plan of a grid point does not change within one context)."""

    def __init__(self) -> None:
        self._plans: dict[int, tuple[Trajectory, Array]] = {}

    def get(self, context: LearnerContext, support: Array, index: int) -> tuple[Trajectory, Array]:
        """(plan under support[index] from the task's start, its Φ (F,))."""
        if index not in self._plans:
            plan = context.plan(support[index], None, 0.0)
            self._plans[index] = (plan, context.features(plan.waypoints_rad))
        return self._plans[index]
