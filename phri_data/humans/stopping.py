"""E-stops as a reward-rational choice of a stopping time, shared by the simulated teacher's
Boltzmann e-stop (`phri_data.humans.teacher`) and the ``rrc`` learner's e-stop likelihood.

Jeon, Milli & Dragan (NeurIPS 2020, Table 1, "e-stop"): the choice set C is the stopping times
and ψ(t) the robot's trajectory up to t, then staying. Their rewards pay for progress, so an
early stop gives something up. This toolkit's features (`phri_data.tasks.features`) are costs
summed over waypoints, with none for progress. Charging the held pose for the rest of the
horizon (the literal "stay") makes an earlier stop cheaper under every θ: it moves less and
holds a pose the plan has not yet made costly. And a stop in a keep-out disc is charged that
disc for the rest of the task (laptop θ0 plan, stop at 8.6 s: 129 cost units under θ* against
100 for not stopping), so it argued for a low weight of the protected feature.

Here a stop at t is charged what the person gives up: the rest of the task, which they will
have done their own way. For weights θ (F,), over W waypoints of the grid,

    cost_θ(t) = θᵀΦ(ξ_{0:t}) + ρ(t) · J*(θ),    ρ(t) = (W − 1 − n(t)) / (W − 1),

* Φ(ξ_{0:t}): the features (cost form) of the trajectory up to t: its positions at the grid
  times before t and at t itself. The stop ends the motion. The pause adds no waypoint cost,
  because the robot does not stay there: the task is finished afterwards;
* n(t): the waypoints that trajectory sums (its length − 1), so ρ(t) is the fraction of
  the task's waypoint costs still to come (1 at t → 0, 0 for "no stop");
* J*(θ) = θᵀΦ(ξ*_θ): the cost of the whole-task plan under θ from the start (`context.plan`),
  the person's own way of doing the task. The rest costs its mean rate per waypoint. The
  exact completion from q(t) would need one plan per stopping time and θ.

Under θ, stopping at t beats running on iff the plan's coming part costs more than the
same share of the person's own plan, θᵀΦ(ξ_{t:T}) > ρ(t) J*(θ). When θ is the weights the
plan was made with, ξ is ξ*_θ and no stop is ever worth it. When θ weighs a feature the
coming part incurs (a cup about to tilt, a path about to cross a laptop), the best stop is
just before that part. Cost units (θ · feature units), as θᵀΦ everywhere in this package.

C is the stopping times still open when the person decided (`stop_choices` ``from_s``):
every waypoint time after 0 for the Boltzmann teacher, who chooses from the whole plan at
t = 0; for a press that reacts to what the robot does (the keep-out e-stop), the press time
and every later waypoint time. A reacting person could not have stopped before they saw the
robot go wrong. Every C contains the last waypoint time, "no stop".
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Features = Callable[[Array], Array]


@dataclass(frozen=True)
class StopChoices:
    """The choice set of one e-stop: candidate stopping times ``times_s`` (S,) s, ascending,
    the last the grid's end ("no stop"); ``phi_run`` (S, F) the features of the trajectory up
    to each; ``remaining`` (S,) ρ(t) in [0, 1]; ``chosen`` the row of the logged stop (None
    when the set was built for a choice still to be made)."""

    times_s: Array
    phi_run: Array
    remaining: Array
    chosen: int | None


def stop_choices(
    features: Features,
    grid_t_s: Array,
    path_t_s: Array,
    path_q_rad: Array,
    from_s: float,
    t_stop_s: float | None = None,
) -> StopChoices:
    """The stopping times after ``from_s`` on the waypoint grid (W,) s (t_stop_s among them
    when given) and their groundings on the nominal path (M,) s / (M, 7) rad, linearly
    interpolated and held at its ends. ``features`` maps waypoints (·, 7) rad to Φ (F,)."""
    grid = np.asarray(grid_t_s, dtype=np.float64)
    times = grid[grid > from_s]
    if t_stop_s is not None:
        times = np.unique(np.append(times, t_stop_s))
    path_t = np.asarray(path_t_s, dtype=np.float64)
    path_q = np.asarray(path_q_rad, dtype=np.float64)
    rows, remaining = [], []
    for t in times:
        run_t = np.append(grid[grid < t], t)
        if len(run_t) < 2:
            run_t = np.array([t, t])
        columns = [np.interp(run_t, path_t, path_q[:, j]) for j in range(path_q.shape[1])]
        run_q = np.stack(columns, axis=1)
        rows.append(features(run_q))
        remaining.append(max(len(grid) - len(run_t), 0) / max(len(grid) - 1, 1))
    chosen = None if t_stop_s is None else int(np.searchsorted(times, t_stop_s))
    return StopChoices(
        times_s=np.asarray(times, dtype=np.float64),
        phi_run=np.asarray(np.stack(rows), dtype=np.float64),
        remaining=np.asarray(remaining, dtype=np.float64),
        chosen=chosen,
    )


def stop_costs(theta: Array, choices: StopChoices, completion_cost: Array) -> Array:
    """cost_θ(t) (K, S) in cost units for weights θ (K, F) and each one's whole-task cost
    J*(θ) = θᵀΦ(ξ*_θ) (K,): θᵀΦ(ξ_{0:t}) + ρ(t) J*(θ) (module doc)."""
    run = np.asarray(theta, dtype=np.float64) @ choices.phi_run.T
    completion = np.asarray(completion_cost, dtype=np.float64)[:, None] * choices.remaining
    return np.asarray(run + completion, dtype=np.float64)
