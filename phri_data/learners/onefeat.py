"""`map-onefeat`: update one feature weight per correction (Bajcsy, Losey, O'Malley, Dragan,
"Learning from Physical Human Corrections, One Feature at a Time", HRI 2018).

Exactly `map` (`phri_data.learners.map_update`, Bajcsy et al. CoRL 2017) except for the update:
at every interaction sample with sensed human torque u_H (7,) N·m,

1. deform the rest of the current plan, ξ_H = ξ_R + μ H u_H over the next n = 5 waypoints;
2. ΔΦ = Φ(ξ_H) − Φ(ξ_R) (F,), and pick the one feature the person most likely meant to change,
   i* = argmax_i |ΔΦ_i / range_i| over the *free* weights (every weight except the first,
   the efficiency weight, which is held at θ0 as in `map`, and any weight whose gain α_i is 0);
3. update only that weight, in cost form θ_i* ← θ_i* − α_i* ΔΦ_i*, clipped to [0, θ_max,i*];
4. replan from the current (t, q) to the goal under the new θ, warm-started from the old plan.

With a single free weight (every study task: efficiency + one task feature) step 2 always picks
it and the learner is `map`, bit for bit.

Normalisation ``range_i`` (feature units; the paper normalises ΔΦ by each feature's range, this
package's choice of how to measure it): at reset, reference plans are computed under θ0 and,
for every free weight i, under θ0 with θ_i raised to θ_max,i (the largest value the learner can
reach); range_i is the spread max − min of Φ_i over those 1 + (#free) plans. A spread below
`MIN_RANGE` (the reference plans do not move that feature) is replaced by 1.0, i.e. that
feature is compared unnormalised. ``feature_ranges={"cup": 2.0, ...}`` overrides the computed
range of the named features with per-task constants; the learner profile may give ranges too
(``hri2018``: the study's cup 1.876 and table 0.692), which the setting overrides. With at most
one free weight, or a range given for every free feature, no reference plans are made.

Defaults: μ = the learner profile's (as `map`: 0.002 rad/(N·m) ``dense``, 0.01
``corl2017``), n = 5 waypoints, α = task.update_gain, clip [θ_min, θ_max] of the profile;
``feature_ranges`` None (all ranges from reference plans).

The deformation (`correction_feature_change`, under the context's learner profile) is shared
with `qmdp`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError
from phri_data.learners.base import Array, LearnerContext, Observation
from phri_data.learners.map_update import (
    MapLearner,
    check_deformation_settings,
    correction_feature_change,
)

MIN_RANGE = 1e-9
"""Feature spreads (feature units) at or below this are replaced by 1.0 (see module doc)."""


def free_weights(context: LearnerContext) -> NDArray[np.bool_]:
    """(F,) True where a weight is learned: not the first (efficiency) weight, gain α_i ≠ 0."""
    free = np.asarray(np.asarray(context.update_gain, dtype=np.float64) != 0.0, dtype=np.bool_)
    free[0] = False
    return free


class OneFeatureLearner(MapLearner):
    """`map` that updates only the weight of the most-changed normalised feature (HRI 2018).

    Learned state: ``theta_`` (F,), ``feature_range_`` (F,) feature units (see module doc),
    ``last_feature_`` (index i* of the last update, or None), ``plan_version_``, ``deformed_``.
    """

    name = "map-onefeat"

    def __init__(
        self,
        mu: float | None = None,
        n_deform: int = 5,
        feature_ranges: Mapping[str, float] | None = None,
    ) -> None:
        check_deformation_settings(self.name, mu, n_deform)
        super().__init__(mu=mu, n_deform=n_deform)
        if feature_ranges is not None and not isinstance(feature_ranges, Mapping):
            raise LearnerError(
                f"{self.name}: feature_ranges must be a mapping feature -> range (set from "
                f"Python, not the command line), got {feature_ranges!r}"
            )
        ranges = dict(feature_ranges or {})
        for key, value in ranges.items():
            if not isinstance(key, str) or not np.isfinite(value) or value <= 0:
                raise LearnerError(
                    f"{self.name}: feature_ranges[{key!r}] must be a finite range > 0, "
                    f"got {value!r}"
                )
        self.feature_ranges = {k: float(v) for k, v in ranges.items()}
        self.feature_range_: Array | None = None
        self.last_feature_: int | None = None

    def reset(self, context: LearnerContext, rng: np.random.Generator) -> None:
        unknown = sorted(set(self.feature_ranges) - set(context.feature_names))
        if unknown:
            raise LearnerError(
                f"{self.name}: feature_ranges names {unknown} not among the task "
                f"{context.task_name!r} features {list(context.feature_names)}"
            )
        super().reset(context, rng)
        self.feature_range_ = self._reference_ranges(context)
        self.last_feature_ = None

    def observe(self, obs: Observation) -> None:
        if not obs.interacting:
            return
        context, plan, theta = self._require()
        change = correction_feature_change(context, plan, obs, self.mu, self.n_deform)
        if change is None:
            return
        self.deformed_, delta_phi = change
        i_star = self._pick_feature(context, delta_phi)
        updated = np.array(theta, dtype=np.float64)
        updated[0] = context.theta0[0]
        if i_star is not None:
            updated[i_star] = theta[i_star] - context.update_gain[i_star] * delta_phi[i_star]
        self.last_feature_ = i_star
        self.theta_ = np.clip(updated, context.theta_min, context.theta_max)
        self._plan = context.plan(self.theta_, obs.q_rad, obs.t_s, plan)
        self.plan_version_ += 1

    def state_dict(self) -> dict[str, Any]:
        out = super().state_dict()
        out["name"] = self.name
        out["feature_ranges"] = dict(self.feature_ranges)
        out["feature_range"] = (
            None if self.feature_range_ is None else [float(v) for v in self.feature_range_]
        )
        out["last_feature"] = self.last_feature_
        return out

    def _pick_feature(self, context: LearnerContext, delta_phi: Array) -> int | None:
        """i* = argmax over free weights of |ΔΦ_i / range_i| (first on ties); None if none."""
        free = free_weights(context)
        if self.feature_range_ is None or not np.any(free):
            return None
        score = np.where(free, np.abs(delta_phi / self.feature_range_), -np.inf)
        return int(np.argmax(score))

    def _reference_ranges(self, context: LearnerContext) -> Array:
        """range_i (F,): the setting, else the profile's (``context.feature_ranges``), else
        from reference plans (module doc; only made when a free feature has no range given);
        ones with at most one free weight."""
        given = {**context.feature_ranges, **self.feature_ranges}
        ranges = np.ones(len(context.feature_names))
        free = free_weights(context)
        names = context.feature_names
        missing = [f for f, k in zip(names, free, strict=True) if k and f not in given]
        if np.count_nonzero(free) > 1 and missing:
            # The plan under θ0 is the initial plan (self._plan), already made by reset.
            _, plan0, theta0 = self._require()
            phis = [context.features(plan0.waypoints_rad)]
            for k in np.flatnonzero(free):
                theta = np.array(theta0, dtype=np.float64)
                theta[k] = context.theta_max[k]
                phis.append(context.start_plan_features(theta))
            spread = np.max(phis, axis=0) - np.min(phis, axis=0)
            ranges = np.where(spread > MIN_RANGE, spread, 1.0)
        for i, feature in enumerate(context.feature_names):
            if feature in given:
                ranges[i] = given[feature]
        return np.asarray(ranges, dtype=np.float64)
