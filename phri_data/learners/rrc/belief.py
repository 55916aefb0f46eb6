"""A belief over θ on `qmdp`'s grid: Bayes updates in log space, mean, entropy.

Support and prior are `qmdp`'s (`phri_data.learners.qmdp`, imported, not copied): for each
free weight n_grid values linspace(0, θ_max,i, n_grid) plus θ0_i, fixed weights at θ0; prior a
point mass at θ0, or (``prior="uniform"``) uniform over the grid, as APReL's uniform prior
(Bıyık et al., HRI 2022). Before every update the belief takes qmdp's transition
b ← (1 − ε) b + ε / G (ε = ``switch_prob``; with the point-mass prior it is what lets the first
feedback move the belief), then b ← b · P(c | θ) / Z.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

from phri_data.learners.base import Array, LearnerContext
from phri_data.learners.onefeat import free_weights
from phri_data.learners.qmdp import theta_grid

PRIORS: Final = ("point-mass", "uniform")
"""Priors over the grid: qmdp's point mass at θ0, or uniform (APReL's)."""


@dataclass(frozen=True)
class GridBelief:
    """support (G, F) weight vectors; probabilities (G,) summing to 1; free (F,) the learned
    weights (the others are θ0 at every support point)."""

    support: Array
    probabilities: Array
    free: NDArray[np.bool_]

    def mixed(self, switch_prob: float) -> Array:
        """(G,) (1 − ε) b + ε / G: the belief the next feedback is predicted from."""
        size = self.probabilities.size
        return np.asarray((1.0 - switch_prob) * self.probabilities + switch_prob / size)

    def updated(self, log_likelihood: Array, switch_prob: float) -> GridBelief:
        """The posterior after the transition and one feedback of log P(c | θ) (G,); the
        transition alone when no support point gives the feedback a positive probability
        (every log P(c | θ) = −inf where the belief is not 0: far past float range)."""
        with np.errstate(divide="ignore"):
            log_post = np.log(self.mixed(switch_prob)) + log_likelihood
        if not np.isfinite(np.max(log_post)):
            return GridBelief(self.support, self.mixed(switch_prob), self.free)
        post = np.exp(log_post - np.max(log_post))
        return GridBelief(self.support, post / np.sum(post), self.free)

    def mean(self, theta0: Array, theta_max: Array) -> Array:
        """E_b[θ] (F,): fixed weights exactly θ0, clipped to [0, θ_max] against round-off."""
        mean = np.where(self.free, self.probabilities @ self.support, theta0)
        return np.asarray(np.clip(mean, 0.0, theta_max), dtype=np.float64)

    def entropy(self) -> float:
        """H(b) in nats (0 for a point mass; log G for uniform)."""
        p = self.probabilities[self.probabilities > 0.0]
        return float(-np.sum(p * np.log(p)))

    def mass_near(self, theta: Array, tol: float = 1e-9) -> float:
        """Probability of the support points within tol (max norm) of theta (F,)."""
        close = np.max(np.abs(self.support - theta[None, :]), axis=1) <= tol
        return float(np.sum(self.probabilities[close]))


def grid_belief(
    context: LearnerContext, n_grid: int, prior: str = "point-mass", learner: str = "rrc"
) -> GridBelief:
    """The prior belief of `context`'s task on qmdp's grid (module doc); a grid of more than
    qmdp's `MAX_GRID_POINTS`, or θ0 outside [0, θ_max], is a `LearnerError` naming
    `learner`."""
    free = free_weights(context)
    support, point_mass = theta_grid(context, free, n_grid, learner)
    uniform = np.full(len(support), 1.0 / len(support))
    return GridBelief(support, uniform if prior == "uniform" else point_mass, free)
