"""log P(c | θ) of one feedback of each kind, vectorised over a belief support Θ (K, F).

Reward-rational choice (Jeon, Milli & Dragan, NeurIPS 2020, Sec. 3 and Table 1) in this
package's cost form (robot cost θᵀΦ, the person's reward −θᵀΦ):

    log P(c | θ) = −β θᵀΦ(ψ(c)) − logsumexp_{c' ∈ C} (−β θᵀΦ(ψ(c'))).

Every function takes the features Φ (·, F) of the grounded choices (`grounding` builds them);
β is a scalar (1 / cost unit) or (F,) per feature, the cost then θᵀ diag(β) Φ. Each returns
(K,) log-likelihoods, one per support point.

* comparison: C = {A, B}, the shown pair; exactly the Bradley–Terry softmax of APReL's
  ``SoftmaxUser`` on a ``PreferenceQuery`` (Bıyık, Talati & Sadigh, "APReL: a library for
  active preference-based reward learning algorithms", HRI 2022; Sadigh et al., RSS 2017);
* correction: C = the plan deformed by the observed push and by the same push scaled by
  s ∈ [−1, 1) (Jeon et al., Table 1, "corrections": ψ(Δq) = ξ_R + μ A⁻¹ Δq, along Δq's line);
* demonstration: C ≈ the demonstration plus deformations of it (Jeon et al., Table 1,
  "demonstrations", with C the trajectories near the demonstration: local optimality, Levine &
  Koltun, ICML 2012);
* e-stop: C = the stopping times, ψ(t) = the trajectory up to t, then the rest of the task
  left undone, charged at the mean waypoint cost of each θ's own whole-task plan (Jeon et al.,
  Table 1, "e-stop", with the progress their rewards pay for; `phri_data.humans.stopping`
  derives it). Its costs are not θᵀΦ of one choice set: they take (K, S) costs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError
from phri_data.humans.stopping import StopChoices, stop_costs

Array = NDArray[np.float64]


def choice_log_likelihood(
    support: Array, phi_choices: Array, chosen: int, beta: float | Array
) -> Array:
    """log P(chosen | θ_k) (K,) for support (K, F), choice features phi_choices (C, F)."""
    weighted = np.asarray(support, dtype=np.float64) * np.asarray(beta, dtype=np.float64)
    return cost_log_likelihood(weighted @ np.asarray(phi_choices, dtype=np.float64).T, chosen)


def cost_log_likelihood(scaled_costs: Array, chosen: int) -> Array:
    """log P(chosen | θ_k) (K,) from β-scaled choice costs (K, C): a softmax of −cost."""
    utility = -np.asarray(scaled_costs, dtype=np.float64)
    peak = np.max(utility, axis=1, keepdims=True)
    log_norm = peak[:, 0] + np.log(np.sum(np.exp(utility - peak), axis=1))
    return np.asarray(utility[:, chosen] - log_norm, dtype=np.float64)


def comparison_log_likelihood(
    support: Array, phi_a: Array, phi_b: Array, chosen: int, beta: float | Array
) -> Array:
    """log P(chosen ∈ {0: A, 1: B} | θ) (K,) for the pair's features phi_a, phi_b (F,)."""
    return choice_log_likelihood(support, np.stack([phi_a, phi_b]), chosen, beta)


def preference_probability(
    support: Array, phi_a: Array, phi_b: Array, beta: float | Array
) -> Array:
    """P(A preferred | θ) (K,) = σ(β θᵀ(Φ_B − Φ_A)), the logistic form of the comparison."""
    diff = (np.asarray(support) * np.asarray(beta)) @ (np.asarray(phi_b) - np.asarray(phi_a))
    return np.asarray(0.5 * (1.0 + np.tanh(0.5 * diff)), dtype=np.float64)


def correction_log_likelihood(
    support: Array, phi_observed: Array, phi_alternatives: Array, beta: float | Array
) -> Array:
    """log P(observed correction | θ) (K,): C = the observed deformed plan (features (F,))
    and the alternative deformations (N, F)."""
    return choice_log_likelihood(support, np.vstack([phi_observed, phi_alternatives]), 0, beta)


def demonstration_log_likelihood(
    support: Array, phi_demonstration: Array, phi_alternatives: Array, beta: float | Array
) -> Array:
    """log P(demonstration | θ) (K,): C = the demonstration (F,) and its deformations (N, F)."""
    return choice_log_likelihood(support, np.vstack([phi_demonstration, phi_alternatives]), 0, beta)


def estop_log_likelihood(
    support: Array, choices: StopChoices, completion_cost: Array, beta: float
) -> Array:
    """log P(stop at the logged time | θ) (K,): ``choices`` the stopping times with the
    logged one's row, completion_cost (K,) each support point's whole-task plan cost
    J*(θ_k) = θ_kᵀΦ(ξ*_θk) (`phri_data.humans.stopping.stop_costs`)."""
    if choices.chosen is None:
        raise LearnerError("rrc: an e-stop's choice set has no logged stop")
    costs = stop_costs(support, choices, completion_cost)
    return cost_log_likelihood(float(beta) * costs, choices.chosen)
