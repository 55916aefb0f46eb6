"""A small, independent reference of APReL's preference learning, to check `rrc` against.

APReL (Bıyık, Talati & Sadigh, "APReL: a library for active preference-based reward learning
algorithms", HRI 2022; github.com/Stanford-ILIAD/APReL at commit
13a1e7f7d93899682a414ce7812f4749dfcbf317) is not on PyPI. What is re-written here, from:

* aprel/learning/user_models.py, ``SoftmaxUser.loglikelihood`` for a ``Preference``:
  ``rewards = beta * reward(query.slate)``; ``rewards[response] - logsumexp(rewards)``, with
  ``reward`` = ``features_matrix @ weights`` (a linear reward);
* aprel/learning/belief_models.py, ``SamplingBasedBelief``: the density its Metropolis-Hastings
  chain samples is ``logprior(params) + user.loglikelihood_dataset(dataset)`` (the sum of
  the feedbacks' log-likelihoods); here that density is evaluated on a finite support and
  normalised, the distribution the chain's samples approximate (no sampling);
* aprel/utils/sampling_utils.py, ``uniform_logprior``: 0 on its support (the unit ball there;
  here the support the caller gives), −inf elsewhere;
* aprel/querying/acquisition_functions.py, ``mutual_information``: over M equally weighted
  belief samples with response probabilities ``probs`` (M, K),
  ``sum(probs * log2(M * probs / sum(probs, axis=0))) / M`` (bits).

APReL's features are in reward form; this toolkit's Φ are in cost form (reward −θᵀΦ), so a
trajectory with cost features Φ is given to the reference as APReL features −Φ.
Plain Python loops, no code shared with `phri_data`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def softmax_user_preference_loglik(
    weights: Sequence[float], slate_features: Sequence[Sequence[float]], response: int, beta: float
) -> float:
    """``SoftmaxUser.loglikelihood`` of one ``Preference`` (APReL reward-form features)."""
    rewards = [
        beta * sum(w * f for w, f in zip(weights, row, strict=True)) for row in slate_features
    ]
    top = max(rewards)
    return rewards[response] - (top + math.log(sum(math.exp(r - top) for r in rewards)))


def sampling_belief_posterior(
    support: Sequence[Sequence[float]],
    dataset: Sequence[tuple[Sequence[Sequence[float]], int]],
    beta: float,
) -> np.ndarray:
    """(G,) the normalised ``logprior + loglikelihood_dataset`` over `support` (uniform prior
    on it); dataset: (slate features (K, d) in APReL's reward form, response) pairs."""
    log_density = [
        sum(softmax_user_preference_loglik(w, slate, r, beta) for slate, r in dataset)
        for w in support
    ]
    top = max(log_density)
    density = [math.exp(v - top) for v in log_density]
    total = sum(density)
    return np.array([d / total for d in density])


def mutual_information_bits(probs: Sequence[Sequence[float]]) -> float:
    """APReL's ``mutual_information`` for response probabilities (M samples, K responses)."""
    m = len(probs)
    k = len(probs[0])
    column = [sum(row[j] for row in probs) for j in range(k)]
    return sum(row[j] * math.log2(m * row[j] / column[j]) for row in probs for j in range(k)) / m
