"""`mine`: the MAP update of CoRL 2017 with a step that shrinks as its updates add up.

`map` (`phri_data.learners.map_update`) moves the weights by the same gain α at every
interacting sample, θ ← clip(θ − α ΔΦ), ΔΦ = Φ(ξ_H) − Φ(ξ_R) the feature change of the
deformed plan. A push lasts many 10 Hz samples, so a single long correction can carry θ̂ to a
clip bound and the next one back. `mine` anneals the gain with the number k of updates it has
made this session (a Robbins–Monro schedule, as in stochastic approximation):

    α_k = α / (1 + decay · k),    θ ← clip(θ − α_k ΔΦ, θ_min, θ_max)

with α the task's update gain (2 cup, 2 table, 100 laptop) and the efficiency weight fixed at
1. ``decay`` = 0 is `map` exactly; the default 0.05 per update halves the gain after 20
updates (2 s of pushing). The deformation (μ, n waypoints) and the replanning are map's, under
the context's learner profile. Over the episodes of a campaign (``context.episode`` > 0) it
keeps θ̂ and k, as `map` keeps θ̂.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError
from phri_data.learners.base import LearnerContext, Observation
from phri_data.learners.map_update import check_deformation_settings, correction_feature_change
from phri_data.planning.trajectory import Trajectory

Array = NDArray[np.float64]

MAX_DECAY = 10.0
"""Largest decay accepted: the gain is a tenth of α after a single update."""


class AnnealedMapLearner:
    """MAP weight update whose step shrinks as α / (1 + decay·k) after k updates (plug-in)."""

    name = "mine"

    def __init__(self, mu: float | None = None, n_deform: int = 5, decay: float = 0.05) -> None:
        check_deformation_settings(self.name, mu, n_deform)
        if isinstance(decay, bool) or not isinstance(decay, int | float):
            raise LearnerError(f"{self.name}: decay must be a number, got {decay!r}")
        if not (math.isfinite(decay) and 0.0 <= decay <= MAX_DECAY):
            raise LearnerError(f"{self.name}: decay must be in [0, {MAX_DECAY}], got {decay!r}")
        self.mu = mu
        self.n_deform = n_deform
        self.decay = float(decay)
        self.theta_: Array | None = None
        self.plan_version_ = 0
        self.deformed_: Trajectory | None = None
        self.n_updates_ = 0
        self._context: LearnerContext | None = None
        self._plan: Trajectory | None = None

    def applies_to(self, task_kind: str) -> bool:
        """Objective tasks only (cup, table, laptop, ...): it learns feature weights."""
        return task_kind == "objective"

    def reset(self, context: LearnerContext, rng: np.random.Generator) -> None:
        """Episode 0: θ̂ = θ0 and no update made yet; a later episode of a campaign keeps θ̂
        and the update count (the step goes on shrinking). Then the plan under θ̂ from the
        task's start."""
        self._context = context
        if context.episode == 0 or self.theta_ is None:
            self.theta_ = np.array(context.theta0, dtype=np.float64)
            self.n_updates_ = 0
        self._plan = context.plan(self.theta_, None, 0.0)
        self.plan_version_ = 1
        self.deformed_ = None

    def observe(self, obs: Observation) -> None:
        """An interacting sample: deform, take the annealed step, replan from (t, q)."""
        if not obs.interacting:
            return
        context, plan, theta = self._require()
        change = correction_feature_change(context, plan, obs, self.mu, self.n_deform)
        if change is None:  # the profile makes no update here (e.g. past the plan's end)
            return
        self.deformed_, delta_phi = change
        step = context.update_gain / (1.0 + self.decay * self.n_updates_)
        updated = theta - step * delta_phi
        updated[0] = context.theta0[0]  # efficiency weight stays 1
        self.theta_ = np.clip(updated, context.theta_min, context.theta_max)
        self._plan = context.plan(self.theta_, obs.q_rad, obs.t_s, plan)
        self.plan_version_ += 1
        self.n_updates_ += 1

    def plan(self) -> Trajectory:
        """The current plan (W waypoints (W, 7) rad at times (W,) s)."""
        return self._require()[1]

    def act(self, obs: Observation) -> Array | None:
        """None: it follows its plan (no direct robot action)."""
        return None

    def state_dict(self) -> dict[str, Any]:
        """Settings, the number of updates and θ̂, JSON-able."""
        mu = self.mu
        if mu is None and self._context is not None:
            mu = self._context.mu_rad_per_nm
        return {
            "name": self.name,
            "mu": mu,
            "n_deform": self.n_deform,
            "decay": self.decay,
            "n_updates": self.n_updates_,
            "theta": None if self.theta_ is None else [float(v) for v in self.theta_],
        }

    def _require(self) -> tuple[LearnerContext, Trajectory, Array]:
        if self._context is None or self._plan is None or self.theta_ is None:
            raise LearnerError(f"learner {self.name!r} used before reset()")
        return self._context, self._plan, self.theta_
