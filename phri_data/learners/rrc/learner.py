"""`RRCLearner`: the registered ``rrc``, one Bayesian learner of θ from every kind of feedback.

A belief over qmdp's θ grid (`belief`) is updated by the reward-rational choice likelihood of
each feedback (`likelihood`, `grounding`; Jeon, Milli & Dragan, NeurIPS 2020), and the robot
plans under its mean: the cost is linear in θ, so that plan is the belief-optimal one (qmdp's
QMDP argument). When the mean moved by more than ``replan_tol`` of a weight's range, it replans
from the feedback's (t, q), warm-started.

* corrections: a correction is the run of interacting samples; its end (the first sample not
  interacting, or the next feedback record) makes one choice of its net push (the sum of its
  samples' torques, applied at its first sample to the plan in force there, which does not
  change during the correction) against that push scaled by s ∈ [−1, 1);
* comparisons: the record's phi_a / phi_b and chosen (`ComparisonRecord`);
* demonstrations: the guided path against deformations of it (`DemonstrationRecord`);
* e-stops: the logged stop time against the later grid times (every grid time for a
  ``boltzmann`` stop, chosen at t = 0) (`EStopRecord`), on the executed samples this learner
  observed up to the stop and the plan in force after it; the rest of the task is charged at
  the mean rate of each grid point's whole-task plan (`phri_data.humans.stopping`).

Queries (`propose_comparison`): whole-task plans from the start under grid weights, the belief's
most probable one and n_candidates − 1 drawn from it; the pair by ``query`` (`query`).
Randomness (a demonstration's alternatives, the query candidates) comes from the generator
given to `reset` and to `propose_comparison`. Settings and their sources:
`phri_data.learners.rrc.settings`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from phri_data.errors import LearnerError
from phri_data.learners.base import Array, LearnerContext, Observation
from phri_data.learners.qmdp import (
    DEFAULT_N_GRID,
    DEFAULT_REPLAN_TOL,
    DEFAULT_SWITCH_PROB,
    correction_betas,
    replan_needed,
)
from phri_data.learners.rrc import grounding, likelihood
from phri_data.learners.rrc.belief import GridBelief, grid_belief
from phri_data.learners.rrc.query import CandidatePlans, candidate_indices, select_pair
from phri_data.learners.rrc.settings import (
    DEFAULT_BETA_COMPARISON,
    DEFAULT_BETA_DEMONSTRATION,
    DEFAULT_BETA_ESTOP,
    DEFAULT_DEMO_STEP_RAD,
    DEFAULT_N_CANDIDATES,
    DEFAULT_N_SAMPLES,
    check_settings,
)
from phri_data.planning.trajectory import Trajectory
from phri_data.schema.feedback import (
    FEEDBACK_KINDS,
    ComparisonRecord,
    DemonstrationRecord,
    Feedback,
    feedback_kind,
    feedback_time_ns,
)

NS_PER_S = 1e9


class RRCLearner:
    """Reward-rational choice learner (see module doc).

    Learned state: ``belief_`` (`GridBelief`: support (G, F), probabilities (G,)); ``theta_``
    (F,) its mean; ``theta_planned_`` (F,) the weights of the current plan;
    ``beta_correction_`` (F,) the corrections' β (the other kinds' scalar βs are in
    ``settings``); ``n_updates_`` per feedback kind; ``plan_version_``; ``deformed_`` (ξ_H of
    the last correction sample, None once another kind of feedback updated the belief);
    ``last_query_`` (the last comparison asked: candidate grid indices, the pair, its kind).
    """

    name = "rrc"

    def __init__(
        self,
        beta_correction: float | None = None,
        beta_comparison: float = DEFAULT_BETA_COMPARISON,
        beta_demonstration: float = DEFAULT_BETA_DEMONSTRATION,
        beta_estop: float = DEFAULT_BETA_ESTOP,
        n_samples: int = DEFAULT_N_SAMPLES,
        query: str = "info-gain",
        n_grid: int = DEFAULT_N_GRID,
        prior: str = "point-mass",
        switch_prob: float = DEFAULT_SWITCH_PROB,
        replan_tol: float = DEFAULT_REPLAN_TOL,
        n_candidates: int = DEFAULT_N_CANDIDATES,
        demo_step_rad: float = DEFAULT_DEMO_STEP_RAD,
        mu: float | None = None,
        n_deform: int = 5,
    ) -> None:
        self.settings: dict[str, Any] = {
            "beta_correction": beta_correction,
            "beta_comparison": beta_comparison,
            "beta_demonstration": beta_demonstration,
            "beta_estop": beta_estop,
            "n_samples": n_samples,
            "query": query,
            "n_grid": n_grid,
            "prior": prior,
            "switch_prob": switch_prob,
            "replan_tol": replan_tol,
            "n_candidates": n_candidates,
            "demo_step_rad": demo_step_rad,
            "mu": mu,
            "n_deform": n_deform,
        }
        check_settings(**self.settings)
        self.belief_: GridBelief | None = None
        self.theta_: Array | None = None
        self.theta_planned_: Array | None = None
        self.beta_correction_: Array | None = None
        self.n_updates_ = dict.fromkeys(FEEDBACK_KINDS, 0)
        self.plan_version_ = 0
        self.deformed_: Trajectory | None = None
        self.last_query_: dict[str, Any] | None = None
        self._context: LearnerContext | None = None
        self._plan: Trajectory | None = None
        self._rng = np.random.default_rng(0)
        self._open: Observation | None = None
        self._executed: list[tuple[float, Array]] = []
        self._grid_t_s = np.zeros(0)
        self._candidates = CandidatePlans()

    def applies_to(self, task_kind: str) -> bool:
        return task_kind == "objective"

    def reset(self, context: LearnerContext, rng: np.random.Generator) -> None:
        """Episode 0 starts from the prior; a later episode from the belief the last one ended
        with (its mean planned)."""
        prior = grid_belief(context, self.settings["n_grid"], self.settings["prior"])
        kept = self.belief_
        if context.episode == 0 or kept is None or kept.support.shape != prior.support.shape:
            self.belief_ = prior
            self.n_updates_ = dict.fromkeys(FEEDBACK_KINDS, 0)
        self._context = context
        self._rng = rng
        beta_correction = self.settings["beta_correction"]
        self.beta_correction_ = correction_betas(context, prior.free, beta_correction)
        theta = self._require_belief().mean(context.theta0, context.theta_max)
        if self.belief_ is prior and self.settings["prior"] == "point-mass":
            theta = np.array(context.theta0, dtype=np.float64)  # the prior's mean, exactly
        self.theta_ = theta
        self.theta_planned_ = theta.copy()
        self._plan = context.plan(theta, None, 0.0)
        self.plan_version_ = 1
        self.deformed_ = None
        self.last_query_ = None
        self._open = None
        self._executed = [(0.0, self._plan.waypoints_rad[0].copy())]
        self._grid_t_s = self._plan.t_s.copy()
        self._candidates = CandidatePlans()

    def observe(self, obs: Observation) -> None:
        context, plan = self._require()
        if obs.t_s > self._executed[-1][0]:
            self._executed.append((float(obs.t_s), np.array(obs.q_rad, dtype=np.float64)))
        if not obs.interacting:
            self._end_correction(obs.t_s, obs.q_rad)
            return
        if self._open is None:
            self._open = obs
        else:
            push = self._open.tau_human_Nm + np.asarray(obs.tau_human_Nm, dtype=np.float64)
            self._open = replace(self._open, tau_human_Nm=push)
        deformed = context.deform(plan, self._open, self._mu(context), self.settings["n_deform"])
        if deformed is not None:
            self.deformed_ = deformed[1]

    def observe_feedback(self, feedback: Feedback) -> None:
        """Update on one comparison, demonstration or e-stop (module doc), after closing a
        correction still open."""
        context, _ = self._require()
        last_t, last_q = self._executed[-1]
        self._end_correction(last_t, last_q)
        support = self._require_belief().support
        t_s = feedback_time_ns(feedback) / NS_PER_S
        kind = feedback_kind(feedback)
        beta = float(self.settings[f"beta_{kind}"])
        q = last_q
        if isinstance(feedback, ComparisonRecord):
            n_features = len(context.feature_names)
            if feedback.phi_a.shape != (n_features,) or feedback.phi_b.shape != (n_features,):
                raise LearnerError(
                    f"{self.name}: comparison {feedback.index} has phi_a / phi_b of shapes "
                    f"{feedback.phi_a.shape} / {feedback.phi_b.shape}, task {context.task_name!r} "
                    f"has {n_features} features"
                )
            log_lik = likelihood.comparison_log_likelihood(
                support, feedback.phi_a, feedback.phi_b, feedback.chosen, beta
            )
        elif isinstance(feedback, DemonstrationRecord):
            phi = grounding.demonstration_choices(
                context.features,
                feedback.waypoints_rad,
                self.settings["n_samples"],
                self.settings["demo_step_rad"],
                self.settings["n_deform"],
                self._rng,
            )
            log_lik = likelihood.demonstration_log_likelihood(support, phi[0], phi[1:], beta)
            q = feedback.waypoints_rad[-1]
        else:
            q = np.asarray(feedback.q_rad, dtype=np.float64)
            decided_s = 0.0 if feedback.reason == "boltzmann" else t_s
            log_lik = self._estop_log_likelihood(t_s, q, decided_s, beta)
        self._update(log_lik, kind, t_s, q)

    def propose_comparison(
        self, t_s: float, rng: np.random.Generator
    ) -> tuple[Trajectory, Trajectory, str]:
        """Two whole-task plans from the start, chosen by the ``query`` rule (module doc)."""
        context, _ = self._require()
        belief = self._require_belief()
        weights = belief.mixed(self.settings["switch_prob"])
        indices = candidate_indices(weights, self.settings["n_candidates"], rng)
        plans = [self._candidates.get(context, belief.support, k) for k in indices]
        phi = np.stack([p[1] for p in plans])
        rule = self.settings["query"]
        chosen = select_pair(
            weights, belief.support, phi, self.settings["beta_comparison"], rule, rng
        )
        i, j, kind = chosen if chosen is not None else (0, min(1, len(plans) - 1), "random")
        self.last_query_ = {
            "t_s": float(t_s),
            "candidates": [int(k) for k in indices],
            "pair": [int(indices[i]), int(indices[j])],
            "query": kind,
        }
        return plans[i][0], plans[j][0], kind

    def plan(self) -> Trajectory:
        return self._require()[1]

    def act(self, obs: Observation) -> Array | None:
        return None

    def state_dict(self) -> dict[str, Any]:
        belief = self.belief_
        return {
            "name": self.name,
            **self.settings,
            "mu": self.settings["mu"] if self._context is None else self._mu(self._context),
            "beta_correction_per_feature": _as_list(self.beta_correction_),
            "theta": _as_list(self.theta_),
            "theta_planned": _as_list(self.theta_planned_),
            "belief": None if belief is None else _as_list(belief.probabilities),
            "theta_grid": None
            if belief is None
            else [[float(v) for v in row] for row in belief.support],
            "entropy_nats": None if belief is None else belief.entropy(),
            "n_updates": dict(self.n_updates_),
            "last_query": self.last_query_,
        }

    def _end_correction(self, t_s: float, q_rad: Array) -> None:
        """Close an open correction: one choice, its net push (the sum of its samples'
        torques) at its first sample, against that push scaled by s ∈ [−1, 1)."""
        if self._open is None:
            return
        context, plan = self._require()
        net, self._open = self._open, None
        choices = grounding.correction_choices(
            context,
            plan,
            net,
            self._mu(context),
            self.settings["n_deform"],
            self.settings["n_samples"],
        )
        if choices is None:
            return
        self.deformed_, phi = choices
        if not np.all(np.isfinite(phi)):
            raise LearnerError(
                f"{self.name}: features of the correction from t = {net.t_s} s are not finite"
            )
        beta = self.beta_correction_ if self.beta_correction_ is not None else 1.0
        support = self._require_belief().support
        log_lik = likelihood.correction_log_likelihood(support, phi[0], phi[1:], beta)
        self._update(log_lik, "correction", t_s, q_rad)

    def _mu(self, context: LearnerContext) -> float:
        """The deformation step μ in use: the setting, else the profile's."""
        return float(context.mu_rad_per_nm if self.settings["mu"] is None else self.settings["mu"])

    def _estop_log_likelihood(
        self, t_stop_s: float, q_stop: Array, decided_s: float, beta: float
    ) -> Array:
        """The stop at t_stop_s among the stopping times after decided_s; each support point's
        completion cost from its whole-task plan (the query candidates' cache)."""
        context, plan = self._require()
        before = [(t, q) for t, q in self._executed if t < t_stop_s]
        times = np.array([t for t, _ in before] + [t_stop_s])
        states = np.vstack([q for _, q in before] + [q_stop])
        choices = grounding.estop_choices(
            context.features, self._grid_t_s, times, states, plan, t_stop_s, decided_s
        )
        support = self._require_belief().support
        completion = np.array(
            [support[k] @ self._candidates.get(context, support, k)[1] for k in range(len(support))]
        )
        return likelihood.estop_log_likelihood(support, choices, completion, beta)

    def _update(self, log_lik: Array, kind: str, t_s: float, q_rad: Array) -> None:
        """Bayes update on one feedback; replan from (t_s, q_rad) when the mean moved."""
        context, plan = self._require()
        self.belief_ = self._require_belief().updated(log_lik, self.settings["switch_prob"])
        self.n_updates_[kind] += 1
        if kind != "correction":
            self.deformed_ = None  # the new plan is not a correction's (the recorder logs it)
        self.theta_ = self.belief_.mean(context.theta0, context.theta_max)
        if not replan_needed(
            self.theta_, self.theta_planned_, context.theta_max, self.settings["replan_tol"]
        ):
            return
        self._plan = context.plan(self.theta_, q_rad, t_s, plan)
        self.theta_planned_ = self.theta_.copy()
        self.plan_version_ += 1

    def _require(self) -> tuple[LearnerContext, Trajectory]:
        if self._context is None or self._plan is None:
            raise LearnerError(f"learner {self.name!r} used before reset()")
        return self._context, self._plan

    def _require_belief(self) -> GridBelief:
        if self.belief_ is None:
            raise LearnerError(f"learner {self.name!r} used before reset()")
        return self.belief_


def _as_list(values: Array | None) -> list[float] | None:
    return None if values is None else [float(v) for v in values]
