"""PoWER: Policy learning by Weighting Exploration with the Returns (episodic form).

Kober & Peters (2009), "Policy search for motor primitives in robotics", NIPS 21; Kober & Peters
(2011), Machine Learning 84, 171–203. With parameter-space exploration that is constant over an
episode, θ_k = θ + ε_k, ε_k ~ N(0, σ² I), the EM-style update is the return-weighted average
of the explorations, taken with importance sampling over the ``n_best`` best rollouts seen so
far (of every iteration, re-weighted against the current θ):

    θ ← θ + Σ_{k ∈ best} R_k (θ_k − θ) / Σ_{k ∈ best} R_k.

PoWER needs R_k ≥ 0 (returns as improper probabilities); the returns J_k (any sign) are
transformed as R_k = exp(h (J_k − J_max) / (J_max − J_min)) over the best set, h = ``h`` = 10
(the exponential transform of Theodorou et al.'s PI², an established choice).

Defaults: n_iterations = 30, rollouts_per_iteration = 8 (evaluated as one batch), n_best = 10,
sigma (exploration std, in parameter units) has no default (the caller's), h = 10. The initial
θ's own return is evaluated once and enters the memory like any rollout; the final θ's return
is evaluated once more and reported (`PoWERResult`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PoWERResult:
    """theta the final parameters; initial_return / final_return their returns; returns (R,)
    of every rollout in order; n_rollouts the number of return evaluations."""

    theta: Array
    initial_return: float
    final_return: float
    returns: Array
    n_rollouts: int


def power_optimise(
    returns_of: Callable[[Array], Array],
    theta0: Array,
    sigma: float,
    rng: np.random.Generator,
    *,
    n_iterations: int = 30,
    rollouts_per_iteration: int = 8,
    n_best: int = 10,
    h: float = 10.0,
) -> PoWERResult:
    """Maximise the return: returns_of(θ (K, *shape)) -> (K,), from theta0 (*shape)."""
    for name, value in (
        ("n_iterations", n_iterations),
        ("rollouts_per_iteration", rollouts_per_iteration),
        ("n_best", n_best),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise LearnerError(f"PoWER {name} must be an integer >= 1, got {value!r}")
    if not (math.isfinite(sigma) and sigma > 0):
        raise LearnerError(f"PoWER sigma must be > 0, got {sigma!r}")
    if not (math.isfinite(h) and h > 0):
        raise LearnerError(f"PoWER h must be > 0, got {h!r}")
    theta = np.array(theta0, dtype=np.float64)
    initial = float(_returns(returns_of, theta[None])[0])
    memory_theta = [theta.copy()]
    memory_return = [initial]
    history = [initial]
    for _ in range(n_iterations):
        trials = theta + rng.normal(0.0, sigma, size=(rollouts_per_iteration, *theta.shape))
        j = _returns(returns_of, trials)
        history.extend(float(v) for v in j)
        memory_theta.extend(trials)
        memory_return.extend(float(v) for v in j)
        theta, memory_theta, memory_return = power_step(
            theta, memory_theta, memory_return, n_best=n_best, h=h
        )
    final = float(_returns(returns_of, theta[None])[0])
    history.append(final)
    return PoWERResult(
        theta=theta,
        initial_return=initial,
        final_return=final,
        returns=np.asarray(history),
        n_rollouts=len(history),
    )


def power_step(
    theta: Array,
    memory_theta: list[Array],
    memory_return: list[float],
    *,
    n_best: int = 10,
    h: float = 10.0,
) -> tuple[Array, list[Array], list[float]]:
    """One PoWER update of θ from the rollouts seen so far (parameters, returns): keeps the
    ``n_best`` best (stable order) and returns the new θ with the kept memory."""
    order = np.argsort(-np.asarray(memory_return), kind="stable")[:n_best]
    kept_theta = [memory_theta[i] for i in order]
    kept_return = [memory_return[i] for i in order]
    best = np.asarray(kept_return)
    spread = float(best[0] - best[-1])
    weights = np.exp(h * (best - best[0]) / spread) if spread > 0 else np.ones(len(best))
    eps = np.asarray(kept_theta) - theta
    updated: Array = theta + np.tensordot(weights, eps, axes=1) / float(weights.sum())
    return updated, kept_theta, kept_return


def _returns(returns_of: Callable[[Array], Array], thetas: Array) -> Array:
    j = np.asarray(returns_of(thetas), dtype=np.float64).reshape(-1)
    if j.shape != (len(thetas),) or not np.all(np.isfinite(j)):
        raise LearnerError(f"PoWER: returns must be finite ({len(thetas)},), got {j!r}")
    return j
