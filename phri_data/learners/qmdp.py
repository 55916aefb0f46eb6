"""`qmdp`: a discrete belief over the objective weights, acting on its expected value.

The robot keeps a belief b(θ) over a grid of weight vectors and treats every physical correction
as a noisy observation of θ (Bajcsy, Losey, O'Malley, Dragan, CoRL 2017; Losey & O'Malley,
"Trajectory deformations from physical human-robot interaction", T-RO 2018). It plans with the
QMDP approximation (Littman, Cassandra, Kaelbling, "Learning policies for partially observable
environments: scaling up", ICML 1995): the value of a plan is its belief-expected value
Σ_θ b(θ) Q(θ, ξ). The cost θᵀΦ(ξ) is linear in θ, so E_b[θᵀΦ(ξ)] = E_b[θ]ᵀΦ(ξ) and the
belief-optimal plan is exactly the optimal plan under E_b[θ]; ``theta_`` = E_b[θ].

At every interacting sample with sensed human torque u_H (7,) N·m:

1. ξ_H = ξ_R + μ H u_H over the next n = 5 waypoints, the same deformation as `map`;
2. transition: b ← (1 − ε) b + ε / G (with probability ε the person's θ is any grid point;
   this lets the point-mass prior at θ0 be revised and keeps every b(θ) > 0 on long streams);
3. Bayes update with the Boltzmann observation model of the correction, Laplace-approximated as
   in the CoRL 2017 derivation; in cost form
   P(ξ_H | ξ_R; θ) ∝ exp(−Σ_i β_i θ_i (Φ_i(ξ_H) − Φ_i(ξ_R)) − λ‖ξ_H − ξ_R‖²).
   The λ term does not depend on θ and cancels in the normalised posterior. No θ-dependent
   normaliser is kept: the Laplace approximation about ξ_R with Φ linearised leaves a term in
   ‖∇Φᵀθ‖² / (4λ), dropped here exactly as the paper drops it for its MAP update (and it would
   need feature gradients the `LearnerContext` does not carry);
4. replan from the current (t, q), warm-started, when E_b[θ] moved by more than the tolerance
   since the last plan: max_i |ΔE_b[θ_i]| / θ_max,i > ``replan_tol``.

Defaults (every one can be passed to the constructor):

- grid: for each free weight i (every weight except the first, the efficiency weight, held at
  θ0 as in `map`, and any weight with gain α_i = 0), ``n_grid`` = 11 values
  linspace(0, θ_max,i, 11) plus θ0_i if it is not one of them; fixed weights take θ0_i. G is
  the product over free weights: 11 for every study task (efficiency fixed at 1).
- prior: a point mass at θ0 (the robot's initial objective, where every learner starts; so
  ``theta_`` = θ0 at reset and the plan is `map`'s initial plan). With no interaction the
  belief stays there.
- β (1 / (weight · feature unit)): ``beta=None`` gives β_i = 12 α_i / θ_max,i², the rationality
  at which the first correction moves the mean of a belief with the spread of a uniform one
  over [0, θ_max,i] (variance θ_max,i² / 12) by map's step −α_i ΔΦ_i: 24 for cup and table
  (α = 2, θ_max = 1), 12 for laptop and human (α = 100, θ_max = 10). A float is one β for
  every feature (the textbook Boltzmann model).
- ε = ``switch_prob`` = 0.1 per interacting sample; ``replan_tol`` = 0.01 (1 % of each weight's
  range); μ = the learner profile's (None; 0.002 rad/(N·m) ``dense``) and n = 5, as `map`.

No randomness is used (the rng passed to reset is not drawn from).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError
from phri_data.learners.base import Array, LearnerContext, Observation
from phri_data.learners.map_update import (
    check_deformation_settings,
    correction_feature_change,
)
from phri_data.learners.onefeat import free_weights
from phri_data.learners.settings import check_int_range, is_number
from phri_data.planning.trajectory import Trajectory

DEFAULT_N_GRID = 11
"""Grid values per free weight, linspace(0, θ_max, 11)."""
DEFAULT_SWITCH_PROB = 0.1
"""ε: per-correction probability that the person's θ is any grid point."""
DEFAULT_REPLAN_TOL = 0.01
"""Replan when E_b[θ_i] moved by more than this fraction of θ_max,i since the last plan."""
MAX_GRID_POINTS = 100_000
"""Largest belief grid accepted (n_grid ** number of free weights)."""
MAX_BETA = 1e6
"""Largest rationality β: far past a hard argmax already (the default is 12 to 24), and small
enough that β θ ΔΦ stays finite in the log posterior."""


class QmdpLearner:
    """Discrete Bayesian belief over θ with QMDP planning on E_b[θ] (see module doc).

    Learned state: ``belief_`` (G,) probabilities over ``theta_grid_`` (G, F) weight vectors;
    ``theta_`` (F,) = E_b[θ]; ``theta_planned_`` (F,) the weights of the current plan;
    ``beta_`` (F,) rationality per feature (0 for fixed weights); ``plan_version_``;
    ``deformed_`` (the last ξ_H); ``n_updates_`` (Bayes updates so far).
    """

    name = "qmdp"

    def __init__(
        self,
        mu: float | None = None,
        n_deform: int = 5,
        n_grid: int = DEFAULT_N_GRID,
        beta: float | None = None,
        switch_prob: float = DEFAULT_SWITCH_PROB,
        replan_tol: float = DEFAULT_REPLAN_TOL,
    ) -> None:
        check_deformation_settings(self.name, mu, n_deform)
        check_int_range(self.name, "n_grid", n_grid, 2, MAX_GRID_POINTS)
        if beta is not None and not (is_number(beta) and 0 < beta <= MAX_BETA):
            raise LearnerError(
                f"{self.name}: beta must be in (0, {MAX_BETA:g}] (or None), got {beta!r}"
            )
        if not (is_number(switch_prob) and 0.0 < switch_prob <= 1.0):
            raise LearnerError(f"{self.name}: switch_prob must be in (0, 1], got {switch_prob!r}")
        if not (is_number(replan_tol) and 0.0 <= replan_tol < math.inf):
            raise LearnerError(
                f"{self.name}: replan_tol must be finite and >= 0, got {replan_tol!r}"
            )
        self.mu = mu
        self.n_deform = n_deform
        self.n_grid = n_grid
        self.beta = beta
        self.switch_prob = switch_prob
        self.replan_tol = replan_tol
        self.theta_: Array | None = None
        self.theta_planned_: Array | None = None
        self.belief_: Array | None = None
        self.theta_grid_: Array | None = None
        self.beta_: Array | None = None
        self.plan_version_ = 0
        self.n_updates_ = 0
        self.deformed_: Trajectory | None = None
        self._context: LearnerContext | None = None
        self._plan: Trajectory | None = None
        self._free: NDArray[np.bool_] | None = None

    def applies_to(self, task_kind: str) -> bool:
        return task_kind == "objective"

    def reset(self, context: LearnerContext, rng: np.random.Generator) -> None:
        """Episode 0 starts from the prior; a later episode from the belief the last one ended
        with (its E_b[θ] planned)."""
        free = free_weights(context)
        grid, prior = theta_grid(context, free, self.n_grid, self.name)
        self._context = context
        self._free = free
        self.theta_grid_ = grid
        self.beta_ = correction_betas(context, free, self.beta)
        theta = self.theta_
        if context.episode == 0 or self.belief_ is None or theta is None:
            self.belief_ = prior
            theta = np.array(context.theta0, dtype=np.float64)  # E_b[θ] of the prior, exactly
            self.n_updates_ = 0
        self.theta_ = theta
        self.theta_planned_ = theta.copy()
        self._plan = context.plan(theta, None, 0.0)
        self.plan_version_ = 1
        self.deformed_ = None

    def observe(self, obs: Observation) -> None:
        if not obs.interacting:
            return
        context, plan, belief, grid = self._require()
        change = correction_feature_change(context, plan, obs, self.mu, self.n_deform)
        if change is None:
            return
        self.deformed_, delta_phi = change
        if not np.all(np.isfinite(delta_phi)):
            raise LearnerError(
                f"{self.name}: feature change of the correction at t = {obs.t_s} s is not "
                f"finite: {delta_phi}"
            )
        beta, _ = self._model()
        mixed = (1.0 - self.switch_prob) * belief + self.switch_prob / belief.size
        log_post = np.log(mixed) - grid @ (beta * delta_phi)
        post = np.exp(log_post - np.max(log_post))
        self.belief_ = post / np.sum(post)
        self.n_updates_ += 1
        self.theta_ = self._expected(context)
        if self._moved(context):
            self._plan = context.plan(self.theta_, obs.q_rad, obs.t_s, plan)
            self.theta_planned_ = self.theta_.copy()
            self.plan_version_ += 1

    def plan(self) -> Trajectory:
        return self._require()[1]

    def act(self, obs: Observation) -> Array | None:
        return None

    def state_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "mu": self._context.mu_rad_per_nm if self.mu is None and self._context else self.mu,
            "n_deform": self.n_deform,
            "n_grid": self.n_grid,
            "beta": self.beta,
            "beta_per_feature": _as_list(self.beta_),
            "switch_prob": self.switch_prob,
            "replan_tol": self.replan_tol,
            "theta": _as_list(self.theta_),
            "theta_planned": _as_list(self.theta_planned_),
            "belief": _as_list(self.belief_),
            "theta_grid": None
            if self.theta_grid_ is None
            else [[float(v) for v in row] for row in self.theta_grid_],
            "n_updates": self.n_updates_,
        }

    def _expected(self, context: LearnerContext) -> Array:
        """E_b[θ] (F,), fixed weights exactly θ0, clipped to [0, θ_max] against round-off."""
        _, _, belief, grid = self._require()
        mean = np.where(self._model()[1], belief @ grid, context.theta0)
        return np.asarray(np.clip(mean, 0.0, context.theta_max), dtype=np.float64)

    def _moved(self, context: LearnerContext) -> bool:
        return replan_needed(self.theta_, self.theta_planned_, context.theta_max, self.replan_tol)

    def _require(self) -> tuple[LearnerContext, Trajectory, Array, Array]:
        if (
            self._context is None
            or self._plan is None
            or self.belief_ is None
            or self.theta_grid_ is None
        ):
            raise LearnerError(f"learner {self.name!r} used before reset()")
        return self._context, self._plan, self.belief_, self.theta_grid_

    def _model(self) -> tuple[Array, NDArray[np.bool_]]:
        """β (F,) and the free-weight mask (F,) set by reset."""
        if self.beta_ is None or self._free is None:
            raise LearnerError(f"learner {self.name!r} used before reset()")
        return self.beta_, self._free


def theta_grid(
    context: LearnerContext, free: NDArray[np.bool_], n_grid: int, learner: str
) -> tuple[Array, Array]:
    """Weight grid (G, F) (module doc) and the point-mass prior (G,) at θ0, of the grid
    learners (`qmdp`, `rrc`); errors name `learner`."""
    theta0 = np.asarray(context.theta0, dtype=np.float64)
    theta_max = np.asarray(context.theta_max, dtype=np.float64)
    axes = []
    for i, name in enumerate(context.feature_names):
        if not free[i]:
            axes.append(np.array([theta0[i]]))
            continue
        if not (np.isfinite(theta_max[i]) and 0.0 <= theta0[i] <= theta_max[i]):
            raise LearnerError(
                f"{learner}: task {context.task_name!r} weight {name!r} needs "
                f"0 <= theta0 <= theta_max, got theta0 = {theta0[i]}, "
                f"theta_max = {theta_max[i]}"
            )
        axes.append(np.unique(np.append(np.linspace(0.0, theta_max[i], n_grid), theta0[i])))
    size = int(np.prod([len(a) for a in axes]))
    if size > MAX_GRID_POINTS:
        raise LearnerError(
            f"{learner}: belief grid of {size} points for task {context.task_name!r} "
            f"exceeds {MAX_GRID_POINTS}; lower n_grid (got {n_grid})"
        )
    mesh = np.meshgrid(*axes, indexing="ij")
    grid = np.stack([m.ravel() for m in mesh], axis=1).astype(np.float64)
    prior = np.all(grid == theta0[None, :], axis=1).astype(np.float64)
    return grid, prior / np.sum(prior)


def correction_betas(context: LearnerContext, free: NDArray[np.bool_], beta: float | None) -> Array:
    """β (F,) of corrections: `beta` for every free weight, or (None) 12 α_i / θ_max,i²
    (module doc); 0 for fixed weights and weights with θ_max = 0."""
    theta_max = np.asarray(context.theta_max, dtype=np.float64)
    gain = np.abs(np.asarray(context.update_gain, dtype=np.float64))
    usable = free & (theta_max > 0.0)
    if beta is not None:
        return np.where(usable, beta, 0.0)
    safe_max = np.where(usable, theta_max, 1.0)
    return np.where(usable, 12.0 * gain / safe_max**2, 0.0)


def replan_needed(
    theta: Array | None, theta_planned: Array | None, theta_max: Array, tol: float
) -> bool:
    """Whether θ̂ left the replan tolerance (a fraction of each weight's range θ_max) around
    the weights of the current plan (always, before the first plan)."""
    if theta is None or theta_planned is None:
        return True
    scale = np.where(theta_max > 0.0, theta_max, 1.0)
    return bool(np.max(np.abs(theta - theta_planned) / scale) > tol)


def _as_list(values: Array | None) -> list[float] | None:
    return None if values is None else [float(v) for v in values]
