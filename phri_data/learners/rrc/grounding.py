"""The choice sets C of corrections, demonstrations and e-stops, as features Φ (·, F).

Each grounding ψ maps a choice to a trajectory (W, 7) rad whose features (cost form) come from
``context.features`` (Jeon, Milli & Dragan, NeurIPS 2020, Table 1). C is infinite for these
kinds; it is approximated by samples (the paper's own suggestion, Sec. 3), drawn from the
learner's generator so that a seed fixes them:

* correction: the correction's net push u_H (7,) N·m (the sum of its samples' torques) and N
  pushes s · u_H, s evenly spaced in [−1, 1): the person could have pushed less far, not at
  all, or the other way, with at most the effort they spent; each deforms the plan in force
  at the correction's start by the learner profile's rule (``context.deform``, Bajcsy et al.,
  CoRL 2017). A slice of the paper's C = Q − Q along the observed direction: pushes of the
  same joint-torque norm in other directions are not what a person pushing at the end
  effector could have done with that effort (the joint-torque norm is not their effort), and
  with them the observed push, rarely the steepest descent in joint space, argued for θ ≈ 0
  in simulated study sessions. No randomness.
* demonstration: the demonstrated path and N deformations of it, each a push of
  ``step_rad`` in a random joint direction at a random waypoint, shaped by the deformation
  vector H over n waypoints (`phri_data.planning.deformation`, μ = 1 rad per unit push); the
  end points never move.
* e-stop: the logged stop and the later times of the task's waypoint grid (every grid time
  for a Boltzmann stop, chosen at t = 0), on the robot's nominal trajectory (the executed
  samples up to the stop, then the plan in force); each charged its run up to t and the rest
  of the task at each θ's own plan's mean rate (`phri_data.humans.stopping`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from phri_data.humans.stopping import StopChoices, stop_choices
from phri_data.learners.base import Array, LearnerContext, Observation
from phri_data.planning.deformation import deformation_displacement
from phri_data.planning.trajectory import Trajectory

Features = Callable[[Array], Array]


def scaled_pushes(tau_Nm: Array, n: int) -> Array:
    """(n, 7) N·m: s · tau_Nm for s in linspace(−1, 1, n + 1) without s = 1 (the observed):
    pushing the other way, not at all (n even) or less far along the observed direction."""
    scales = np.linspace(-1.0, 1.0, n + 1)[:-1]
    return np.asarray(np.outer(scales, tau_Nm), dtype=np.float64)


def correction_choices(
    context: LearnerContext,
    plan: Trajectory,
    obs: Observation,
    mu: float,
    n_deform: int,
    n_samples: int,
) -> tuple[Trajectory, Array] | None:
    """(ξ_H of the push obs.tau_human_Nm at obs, Φ (1 + N, F) with the observed choice in row
    0 and the `scaled_pushes` after it), or None when the profile makes no update at obs."""
    observed = context.deform(plan, obs, mu, n_deform)
    if observed is None:
        return None
    rows = [context.features(observed[1].waypoints_rad)]
    for tau in scaled_pushes(np.asarray(obs.tau_human_Nm, dtype=np.float64), n_samples):
        alternative = context.deform(plan, replace(obs, tau_human_Nm=tau), mu, n_deform)
        if alternative is not None:
            rows.append(context.features(alternative[1].waypoints_rad))
    return observed[1], np.asarray(np.stack(rows), dtype=np.float64)


def demonstration_choices(
    features: Features,
    waypoints_rad: Array,
    n_samples: int,
    step_rad: float,
    n_deform: int,
    rng: np.random.Generator,
) -> Array:
    """Φ (1 + N, F): the demonstrated path (W, 7) in row 0, then N deformations of it (none
    when W < 3: no interior waypoint to move)."""
    path = np.asarray(waypoints_rad, dtype=np.float64)
    rows = [features(path)]
    n_points = path.shape[0]
    if n_points >= 3:
        for _ in range(n_samples):
            direction = rng.standard_normal(path.shape[1])
            push = np.asarray(
                direction * (step_rad / max(float(np.linalg.norm(direction)), 1e-300))
            )
            start = int(rng.integers(1, n_points - 1))
            moved = deformation_displacement(n_points, push, start, 1.0, n_deform)
            rows.append(features(path + moved))
    return np.asarray(np.stack(rows), dtype=np.float64)


def nominal_path(
    executed_t_s: Array, executed_q_rad: Array, plan: Trajectory, t_stop_s: float
) -> tuple[Array, Array]:
    """(times (M',) s, positions (M', 7) rad): the executed samples (M,) / (M, 7) up to and
    including t_stop_s, then the waypoints of the plan in force after it."""
    executed_t = np.asarray(executed_t_s, dtype=np.float64)
    keep = executed_t <= t_stop_s
    after = plan.t_s > t_stop_s
    times = np.concatenate([executed_t[keep], plan.t_s[after]])
    states = np.vstack([np.asarray(executed_q_rad)[keep], plan.waypoints_rad[after]])
    return times, np.asarray(states, dtype=np.float64)


def estop_choices(
    features: Features,
    grid_t_s: Array,
    executed_t_s: Array,
    executed_q_rad: Array,
    plan: Trajectory,
    t_stop_s: float,
    from_s: float,
) -> StopChoices:
    """The choice set of a logged stop at t_stop_s: the grid times (W,) s after from_s and
    t_stop_s, grounded on `nominal_path`. executed_* must end at (t_stop_s, q at the stop)."""
    times, states = nominal_path(executed_t_s, executed_q_rad, plan, t_stop_s)
    return stop_choices(features, grid_t_s, times, states, from_s, t_stop_s)
