"""A simulated teacher: the session's person answering comparisons, demonstrating and
pressing the e-stop, all from one θ* and one rationality β per kind.

Every answer is a Boltzmann-rational choice (reward-rational choice, Jeon, Milli & Dragan,
NeurIPS 2020) in cost form: the person's reward of a trajectory ξ is −θ*ᵀΦ(ξ), so

* a comparison of A and B is answered A with P(A) = σ(−β_c (θ*ᵀΦ_A − θ*ᵀΦ_B));
* a demonstration is chosen among candidate trajectories ξ_k with P(k) ∝ exp(−β_d θ*ᵀΦ(ξ_k));
* a Boltzmann e-stop picks a waypoint time t of the plan with P(t) ∝ exp(−β_e cost(t)),
  cost(t) = θ*ᵀΦ(ξ_{0:t}) + ρ(t) θ*ᵀΦ(ξ*): the run up to t and the rest of the task (share
  ρ(t) of its waypoints) at the mean rate of the person's own plan ξ* (`phri_data.humans.
  stopping`, the rrc learner's e-stop model too). They stop just before the plan's costly
  part, not at its first waypoint. The "keep-out" e-stop (`phri_data.tasks.zones`) is pressed
  ``estop_reaction_s`` after the end effector enters the task's zone.

Physical corrections keep the session's `HumanModel` (its own β, the calibrated one when the
session's human parameters come from ``phri calibrate``: that β scores correction candidates,
not trajectories, so it is not reused here).

Default βs. APReL (Bıyık et al., "APReL: a library for active preference-based reward
learning algorithms", HRI 2022) and Sadigh et al. ("Active preference-based learning of
reward functions", RSS 2017) model the person with β = 1 per unit of reward on their feature
scale. On this toolkit's study tasks (θ* = [1, 1] or [1, 10], features of 31 waypoints) the
θ0 and θ*-optimal plans differ by 5–100 cost units, and plans of nearby weights by 0.5–3, so
β = 1 per cost unit answers clear pairs almost always right and near pairs 60–95 % right:
noisy but informative. Demonstrations and e-stops take the same β = 1 (APReL's ``beta_D``
default is 1 too); all three are parameters (`TeacherParams`).

Response time. The decision is a drift-diffusion process with symmetric bounds (the EZ-
diffusion model, Wagenmakers, van der Maas & Grasman, Psychon. Bull. Rev. 14, 2007) whose
drift is proportional to the cost difference, v a / s² = β |Δ|, which reproduces the logistic
choice above exactly (Clithero, J. Econ. Behav. Organ. 148, 2018; used for comparison
queries by Li et al., "Enhancing preference-based linear bandits via human response time",
NeurIPS 2024). Its mean decision time is  T_max · tanh(x/2) / (x/2), x = β |Δ|: the longest,
T_max = a²/(4 s²), for an indifferent pair, shorter for easier ones. A response is
``non_decision_s`` + that mean × a mean-one log-normal factor (σ = ``response_noise``), capped
at ``max_response_s``. Defaults: 1 s non-decision time (watching the two paths replayed side by
side and pressing a key) and T_max = 2 s, in the 1–3 s range of binary value-based choices
(Clithero 2018), σ = 0.3, cap 10 s.

Draws: each comparison takes exactly two numbers of the teacher's generator (a uniform, a
normal), each demonstration or Boltzmann e-stop choice one uniform (a demonstration's
candidates are drawn from the same generator first, `phri_data.recorders.kinesthetic`), so a
session is reproducible whatever the answers.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from phri_data.errors import HumanModelError
from phri_data.humans.stopping import StopChoices, stop_costs

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class TeacherParams:
    """Every parameter of the teacher (module docstring for the sources of the defaults).

    beta_comparison, beta_demonstration, beta_estop: inverse temperatures per cost unit (1/θᵀΦ),
    ≥ 0 (0: uniformly random answers); estop_reaction_s: 0.2 s from entering the keep-out zone
    to the press (a simple visual reaction time); non_decision_s: 1 s; max_decision_s: 2 s, the
    mean decision time of an indifferent pair; response_noise: 0.3 (log-normal σ);
    max_response_s: 10 s, the longest response; n_demo_candidates: 16 deformations of the
    preferred path a demonstration is chosen among; demo_deform_rad: 0.1 rad, their joint
    amplitude.
    """

    beta_comparison: float = 1.0
    beta_demonstration: float = 1.0
    beta_estop: float = 1.0
    estop_reaction_s: float = 0.2
    non_decision_s: float = 1.0
    max_decision_s: float = 2.0
    response_noise: float = 0.3
    max_response_s: float = 10.0
    n_demo_candidates: int = 16
    demo_deform_rad: float = 0.1

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise HumanModelError(f"teacher parameter {f.name} must be a number, got {value!r}")
            lo, hi = _RANGES[f.name]
            if not (math.isfinite(value) and lo <= value <= hi):
                raise HumanModelError(
                    f"teacher parameter {f.name}={value!r} is out of range [{lo:g}, {hi:g}]"
                )
        if self.non_decision_s >= self.max_response_s:
            raise HumanModelError(
                f"teacher parameter non_decision_s={self.non_decision_s!r} must be below "
                f"max_response_s={self.max_response_s!r}"
            )
        if self.n_demo_candidates != int(self.n_demo_candidates):
            raise HumanModelError(
                f"teacher parameter n_demo_candidates={self.n_demo_candidates!r} must be an integer"
            )
        object.__setattr__(self, "n_demo_candidates", int(self.n_demo_candidates))

    def to_dict(self) -> dict[str, float | int]:
        """Every field, JSON-able."""
        return dataclasses.asdict(self)


_RANGES: dict[str, tuple[float, float]] = {
    "beta_comparison": (0.0, 1e6),
    "beta_demonstration": (0.0, 1e6),
    "beta_estop": (0.0, 1e6),
    "estop_reaction_s": (0.0, 5.0),
    "non_decision_s": (1e-3, 60.0),
    "max_decision_s": (0.0, 60.0),
    "response_noise": (0.0, 3.0),
    "max_response_s": (1e-3, 120.0),
    "n_demo_candidates": (1, 1000),
    "demo_deform_rad": (0.0, 1.0),
}


def teacher_params(overrides: dict[str, float]) -> TeacherParams:
    """Defaults with some fields replaced; an unknown name raises `HumanModelError`."""
    valid = {f.name for f in dataclasses.fields(TeacherParams)}
    unknown = sorted(set(overrides) - valid)
    if unknown:
        raise HumanModelError(
            f"unknown teacher parameter(s) {', '.join(unknown)}; valid: {', '.join(sorted(valid))}"
        )
    return TeacherParams(**overrides)  # type: ignore[arg-type]


def logistic(x: float) -> float:
    """σ(x) = 1 / (1 + e^(−x)), without overflow."""
    return 0.5 * (1.0 + math.tanh(0.5 * x))


class FeedbackTeacher:
    """Answers with the weights θ* (F,) and `TeacherParams`, drawing from ``rng``."""

    def __init__(
        self, theta_star: ArrayLike, params: TeacherParams, rng: np.random.Generator
    ) -> None:
        self.theta_star = np.asarray(theta_star, dtype=np.float64)
        self.params = params
        self.rng = rng

    def cost(self, phi: ArrayLike) -> float:
        """θ*ᵀΦ of a feature vector Φ (F,), cost form."""
        return float(self.theta_star @ np.asarray(phi, dtype=np.float64))

    def probability_a(self, phi_a: ArrayLike, phi_b: ArrayLike) -> float:
        """P(the person prefers A) = σ(−β_c (θ*ᵀΦ_A − θ*ᵀΦ_B))."""
        return logistic(-self.params.beta_comparison * (self.cost(phi_a) - self.cost(phi_b)))

    def mean_decision_s(self, phi_a: ArrayLike, phi_b: ArrayLike) -> float:
        """EZ-diffusion mean decision time (s): T_max · tanh(x/2)/(x/2), x = β_c |Δcost|."""
        half = 0.5 * self.params.beta_comparison * abs(self.cost(phi_a) - self.cost(phi_b))
        ratio = 1.0 if half < 1e-8 else math.tanh(half) / half
        return self.params.max_decision_s * ratio

    def compare(self, phi_a: ArrayLike, phi_b: ArrayLike) -> tuple[int, float]:
        """The answer to a comparison: chosen (0 for A, 1 for B) and the response time (s) in
        (0, max_response_s]."""
        p = self.params
        u, z = float(self.rng.random()), float(self.rng.standard_normal())
        chosen = 0 if u < self.probability_a(phi_a, phi_b) else 1
        factor = math.exp(p.response_noise * z - 0.5 * p.response_noise**2)
        decision = min(self.mean_decision_s(phi_a, phi_b) * factor, p.max_response_s)
        return chosen, min(p.non_decision_s + decision, p.max_response_s)

    def choose(self, phis: ArrayLike, beta: float) -> int:
        """Index of a Boltzmann choice among K feature vectors (K, F): P(k) ∝ exp(−β θ*ᵀΦ_k)."""
        return self._boltzmann(np.asarray(phis, dtype=np.float64) @ self.theta_star, beta)

    def _boltzmann(self, costs: F64, beta: float) -> int:
        """Index drawn with P(k) ∝ exp(−β cost_k) from costs (K,), one uniform."""
        weights = np.exp(-beta * (costs - costs.min()))
        cumulative = np.cumsum(weights / weights.sum())
        u = float(self.rng.random())
        return min(int(np.searchsorted(cumulative, u, side="right")), len(costs) - 1)

    def choose_demonstration(self, phis: ArrayLike) -> int:
        """The demonstrated candidate among (K, F) feature vectors (β_d)."""
        return self.choose(phis, self.params.beta_demonstration)

    def stop_probabilities(self, choices: StopChoices, phi_own_plan: ArrayLike) -> F64:
        """P(stop at each of ``choices.times_s``) (S,) under θ* and β_e, the rest of the task
        charged at the mean rate of the person's own whole-task plan, features phi_own_plan
        (F,) (`phri_data.humans.stopping`)."""
        costs = self._stop_costs(choices, phi_own_plan)
        weights = np.exp(-self.params.beta_estop * (costs - costs.min()))
        return np.asarray(weights / weights.sum(), dtype=np.float64)

    def choose_stop(self, choices: StopChoices, phi_own_plan: ArrayLike) -> int:
        """The row of ``choices`` the person stops at (`stop_probabilities`); the last row is
        "no stop"."""
        return self._boltzmann(self._stop_costs(choices, phi_own_plan), self.params.beta_estop)

    def _stop_costs(self, choices: StopChoices, phi_own_plan: ArrayLike) -> F64:
        own = np.array([self.cost(phi_own_plan)])
        return np.asarray(stop_costs(self.theta_star[None, :], choices, own)[0], dtype=np.float64)
