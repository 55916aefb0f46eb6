"""The `Learner` protocol: one interface for every way of learning from physical corrections.

Life cycle (the session loop and the replay evaluator drive it identically)::

    learner.reset(context, rng)      # initial plan from θ0
    for each interaction sample:     # 10 Hz, see `Observation`
        learner.observe(obs)         # may deform / update θ̂ / replan
        traj = learner.plan()        # the trajectory the impedance controller tracks
    learner.act(obs)                 # RL learners: a robot action; plan-following ones: None

Learned state ends in ``_`` (scikit-learn style): ``theta_`` (current estimate or None),
``plan_version_`` (increments on every new plan), ``deformed_`` (last deformed trajectory or None).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from phri_data.planning.trajectory import Trajectory
from phri_data.schema.feedback import Feedback

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Observation:
    """One interaction sample (the study's 10 Hz torque sample).

    t_s: session time at the end of the sample (s); q_rad, qd_rad_s (7,) joint state then;
    tau_human_Nm (7,) mean sensed human joint torque over the sample period;
    interacting: whether any |τ_H,j| exceeds the study's per-joint threshold;
    ee_pos_world_m (3,); wrench_ee_N (6,) mean human wrench (simulation only; zeros on real logs).
    """

    t_s: float
    q_rad: Array
    qd_rad_s: Array
    tau_human_Nm: Array
    interacting: bool
    ee_pos_world_m: Array
    wrench_ee_N: Array


@dataclass(frozen=True)
class LearnerContext:
    """What a learner may use about the task, as pure functions.

    feature_names (F,); theta0 / theta_star / theta_max / update_gain (F,) in feature order;
    features(ξ (W,7)) -> Φ (F,) in cost form; plan(θ, q_start (7,) or None, t_start_s) -> the
    optimal trajectory under θ from (t_start, q_start) to the goal over the rest of the task's
    waypoint grid (None: the task's start configuration at t = 0); an optional fourth argument
    ``warm`` (a Trajectory) warm-starts the optimiser.

    The learner profile (`phri_data.learners.profiles`) that built the context fixes how a
    correction is turned into an update: ``profile`` its name; ``theta_min`` (F,) the lower
    clip of the weights; ``mu_rad_per_nm`` the default deformation step μ of the learners that
    deform (their ``mu`` setting overrides it); ``deform(plan, obs, mu, n)`` -> (ξ_R (W', 7),
    ξ_H Trajectory (W',)) over which ΔΦ = Φ(ξ_H) − Φ(ξ_R) is taken, or None when the profile
    makes no update at this sample (e.g. the end of the plan); ``feature_ranges`` the
    profile's normalisation range per feature name (feature units; empty: none), used by the
    one-feature update.

    ``episode`` is the episode's number in a campaign of episodes with the same participant
    (0: the first, or a lone session). `Learner.reset` with ``episode == 0`` forgets everything;
    with ``episode > 0`` a learner that learns over episodes keeps what it learnt (θ̂, belief, GP
    dictionary, motion-policy parameters) and starts the new episode from it, and one that does
    not forgets as in episode 0.
    """

    task_name: str
    task_kind: str
    feature_names: tuple[str, ...]
    theta0: Array
    theta_star: Array
    theta_max: Array
    update_gain: Array
    duration_s: float
    features: Callable[[Array], Array]
    plan: Callable[..., Trajectory]
    profile: str
    theta_min: Array
    mu_rad_per_nm: float
    deform: Callable[[Trajectory, Observation, float, int], tuple[Array, Trajectory] | None]
    feature_ranges: Mapping[str, float]
    episode: int = 0

    def start_plan_features(self, theta: Array) -> Array:
        """Φ (F,) of the plan under θ (F,) from the task's start at t = 0 (no warm start): what a
        robot that learned θ would do (final regret, the θ*-optimal plan)."""
        return self.features(self.plan(theta, None, 0.0).waypoints_rad)


class Learner(Protocol):
    """A learner of the human's objective from physical corrections (see module docstring)."""

    name: str
    theta_: Array | None
    plan_version_: int
    deformed_: Trajectory | None

    def applies_to(self, task_kind: str) -> bool:
        """Whether this learner can run on tasks of this kind ("objective"/"collaborative")."""
        ...

    def reset(self, context: LearnerContext, rng: np.random.Generator) -> None:
        """Start an episode and make its initial plan: forget everything learned when
        ``context.episode == 0``, else keep what carries over (see `LearnerContext`)."""
        ...

    def observe(self, obs: Observation) -> None:
        """Consume one interaction sample."""
        ...

    def plan(self) -> Trajectory:
        """The current plan."""
        ...

    def act(self, obs: Observation) -> Array | None:
        """A direct robot action (RL learners) or None (plan-following learners)."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """JSON-able learned state and settings, for logging."""
        ...


@runtime_checkable
class FeedbackLearner(Learner, Protocol):
    """A `Learner` that also learns from comparisons, demonstrations and e-stops
    (`phri_data.schema.feedback`), such as ``rrc``. The session protocol and the replay
    evaluator hand it every such record, in time order with its interaction samples; a learner
    without these methods gets corrections only.
    """

    def observe_feedback(self, feedback: Feedback) -> None:
        """Consume one comparison answer, demonstration or e-stop (may update θ̂ and replan)."""
        ...

    def propose_comparison(
        self, t_s: float, rng: np.random.Generator
    ) -> tuple[Trajectory, Trajectory, str]:
        """The next comparison query at session time t_s: trajectories A and B to show, and
        how the pair was chosen (a `phri_data.schema.feedback.QUERY_KINDS` name)."""
        ...


LearnerFactory = Callable[..., Learner]
