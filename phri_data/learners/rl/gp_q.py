"""`gp-q`: Q-learning with a sparse online GP Q function on the collaborative tasks.

The learning core and its citations (GP-Q of Chowdhary et al. 2014 on the sparse online GP of
Csató & Opper 2002 / GPTD dictionaries of Engel et al. 2003, 2005; prediction-based action
selection after Ghadirzadeh et al. 2016; the four combinations of Knox & Stone 2010, 2012) are
documented in `phri_data.learners.rl.agent`; this module connects them to the session.

Per interaction sample (dt = 0.1 s, the task's RL step) with observation ``obs``: state s = [p, v],
p = FK(q) and v = J_v(q) q̇ of link 7 (world m, m/s; from the joints, so logs without EE positions
work too; ``obs.ee_pos_world_m`` is not used); a_h = the sample's mean human force
``obs.wrench_ee_N[:3]`` (N; zero on real logs, which carry no wrench); r_task(s) from the task (−‖p
− goal‖ − 0.1). The agent returns the robot force a_r (3,) N; `ImpedanceReference` integrates the
task's virtual impedance model with a_r + a_h and turns it into the next joint plan by IK
(`plan_version_` + 1 per sample). `act(obs)` returns that a_r (the action chosen for the latest
observation; an observation not yet observed is observed first).

``theta_`` = [1, β]: the fixed trade-off weights [task, human] (cost form, the task's feature
order) that the learner optimises; it is not learnt from data (the task's θ* is never read).
``deformed_`` stays None. Applies to ``collaborative`` tasks only; the task object is looked up
as ``TASKS.get(context.task_name)`` and must be a `CollaborativeTask`.

Parameters (keywords; numbers may be given as text): combine = "reward-shaping", beta = 0.005 N⁻²,
gamma = 0.9, learning_rate = 0.5, alpha = 1.0, lam = 2.0, sigma_min_N = 0.5 N, levels = 3, epsilon
= 0.1, share_probability = 0.5, budget = 100, novelty_tol = 0.05, signal_std = 5, noise_std = 1
(see `GPQSettings`), coast_steps = 2, max_speed_m_s = 0.5 m/s and min_height_m = 0.05 m (see
`ImpedanceReference`), human_weight_decay = 1 (β of episode e is β·decay^e, Knox & Stone's
annealing over episodes; 1: none). The force limit is the task's ``max_robot_force_N`` (30 N,
per axis).

Episodes. `reset` with ``context.episode > 0`` keeps the Q function (GP dictionary, reward
mean) and starts the episode with the filter at rest; ``episode_return_`` sums the shaped reward
r_task − β‖a_h‖² of the episode so far.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError
from phri_data.learners.base import LearnerContext, Observation
from phri_data.learners.rl.agent import GPQAgent, GPQSettings
from phri_data.learners.rl.params import as_float, as_int
from phri_data.learners.rl.reference import ImpedanceReference
from phri_data.planning.trajectory import Trajectory
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS, CollaborativeTask

Array = NDArray[np.float64]
Number = float | int | str


MAX_COAST_STEPS = 100
"""Longest coast of the reference (RL steps of 0.1 s: 10 s); one IK solve per step per sample."""
MAX_SPEED_M_S = 10.0
"""Largest speed cap (m/s), 20 times the default 0.5; it only limits the reference."""
ARM_REACH_M = 1.0
"""Bound on |min_height_m| (m): the JACO2 reaches about 0.9 m from its base, so a floor
further away leaves no reachable reference."""
GPQ_FLOAT_SETTINGS = (
    "beta",
    "gamma",
    "learning_rate",
    "alpha",
    "lam",
    "sigma_min_N",
    "epsilon",
    "share_probability",
    "novelty_tol",
    "signal_std",
    "noise_std",
)
"""`GPQSettings` fields a user may set as numbers (the force limit and step come from the task)."""
GPQ_INT_SETTINGS = ("levels", "budget")


def gpq_settings(name: str, max_force_N: float, dt_s: float, **params: Any) -> GPQSettings:
    """`GPQSettings` from keyword parameters given as numbers or text (learner `name`)."""
    values: dict[str, Any] = {}
    for key, value in params.items():
        if key == "combine":
            values[key] = str(value)
        elif key in GPQ_FLOAT_SETTINGS:
            values[key] = as_float(name, key, value)
        elif key in GPQ_INT_SETTINGS:
            values[key] = as_int(name, key, value)
        else:
            raise LearnerError(f"{name}: unknown parameter {key!r}")
    return GPQSettings(max_force_N=max_force_N, dt_s=dt_s, learner=name, **values)


class CollaborativeRLLearner:
    """Session plumbing shared by `gp-q` and `hierarchical` (see the module docstring)."""

    name = "collaborative-rl"
    extra_settings = ("combine", *GPQ_FLOAT_SETTINGS, *GPQ_INT_SETTINGS)
    """Settings read from ``**gpq_params`` (`phri_data.learners.factory.learner_settings`)."""

    def __init__(
        self,
        coast_steps: int | str = 2,
        max_speed_m_s: Number = 0.5,
        min_height_m: Number = 0.05,
        human_weight_decay: Number = 1.0,
        **gpq_params: Any,
    ) -> None:
        self.coast_steps = as_int(self.name, "coast_steps", coast_steps)
        self.human_weight_decay = as_float(self.name, "human_weight_decay", human_weight_decay)
        if not 0 < self.human_weight_decay <= 1:
            raise LearnerError(
                f"{self.name}: human_weight_decay must be in (0, 1], got {human_weight_decay!r}"
            )
        self.max_speed_m_s = as_float(self.name, "max_speed_m_s", max_speed_m_s)
        self.min_height_m = as_float(self.name, "min_height_m", min_height_m)
        if not 1 <= self.coast_steps <= MAX_COAST_STEPS:
            raise LearnerError(
                f"{self.name}: coast_steps must be in [1, {MAX_COAST_STEPS}], got {coast_steps!r}"
            )
        if not 0 < self.max_speed_m_s <= MAX_SPEED_M_S:
            raise LearnerError(
                f"{self.name}: max_speed_m_s must be in (0, {MAX_SPEED_M_S:g}] m/s, "
                f"got {max_speed_m_s!r}"
            )
        if not -ARM_REACH_M <= self.min_height_m <= ARM_REACH_M:
            raise LearnerError(
                f"{self.name}: min_height_m must be in [-{ARM_REACH_M:g}, {ARM_REACH_M:g}] m, "
                f"got {min_height_m!r}"
            )
        self._gpq_params = dict(gpq_params)
        # validate now (with a nominal force limit and step); reset() rebuilds with the task's
        self.settings = gpq_settings(self.name, 30.0, 0.1, **self._gpq_params)
        GPQAgent(self.settings)  # checks the sparse-GP settings too
        self.theta_: Array | None = None
        self.plan_version_ = 0
        self.deformed_: Trajectory | None = None
        self.task_: CollaborativeTask | None = None
        self._kinematics: ArmKinematics | None = None
        self.agent_: GPQAgent | None = None
        self._reference: ImpedanceReference | None = None
        self._plan: Trajectory | None = None
        self._last_t: float | None = None
        self.last_action_ = np.zeros(3)
        self.episode_ = 0
        self.episode_return_ = 0.0
        """Shaped return Σ r_task − β‖a_h‖² of the episode so far (the low level's reward)."""
        self.last_episode_return_ = 0.0
        """``episode_return_`` of the previous episode (read by `hierarchical`'s PoWER)."""

    def applies_to(self, task_kind: str) -> bool:
        return task_kind == "collaborative"

    def reset(self, context: LearnerContext, rng: np.random.Generator) -> None:
        task = self._collaborative_task(context)
        self.task_ = task
        settings = gpq_settings(
            self.name, float(task.max_robot_force_N), float(task.rl_dt_s), **self._gpq_params
        )
        self.episode_ = context.episode
        if context.episode > 0 and self.agent_ is not None:
            decay = self.human_weight_decay**context.episode
            self.settings = dataclasses.replace(settings, beta=settings.beta * decay)
            self.agent_.settings = self.settings
            self.agent_.start_episode(rng)
        else:
            self.settings = settings
            self.agent_ = GPQAgent(self.settings)
            self.agent_.reset(rng)
        self._plan = self._new_reference(task).reset()
        self.theta_ = np.array([1.0, self.settings.beta])
        self.plan_version_ = 1
        self.deformed_ = None
        self._last_t = None
        self.last_action_ = np.zeros(3)
        self.last_episode_return_ = self.episode_return_
        self.episode_return_ = 0.0
        self._reset_high_level(task, rng, context.episode)

    def _collaborative_task(self, context: LearnerContext) -> CollaborativeTask:
        """The context's task; LearnerError for a task that is not collaborative."""
        if context.task_kind != "collaborative":
            raise LearnerError(
                f"learner {self.name!r} applies to collaborative tasks only, got "
                f"{context.task_kind} task {context.task_name!r}"
            )
        task = TASKS.get(context.task_name)
        if not isinstance(task, CollaborativeTask):
            raise LearnerError(
                f"{self.name}: task {context.task_name!r} is not a CollaborativeTask"
            )
        return task

    def _new_reference(self, task: CollaborativeTask) -> ImpedanceReference:
        """A fresh `ImpedanceReference` on `task` (the arm's kinematics built once), the
        learner's from now on."""
        if self._kinematics is None:
            self._kinematics = ArmKinematics()
        self._reference = ImpedanceReference(
            task,
            self._kinematics,
            coast_steps=self.coast_steps,
            max_speed_m_s=self.max_speed_m_s,
            min_height_m=self.min_height_m,
        )
        return self._reference

    def _reset_high_level(
        self, task: CollaborativeTask, rng: np.random.Generator, episode: int
    ) -> None:
        """Hook for `hierarchical` (runs after the low level is reset)."""

    def _low_level_on(self) -> bool:
        """Whether the low level learns and acts this episode (`hierarchical`: not during its
        high-level episodes)."""
        return True

    def _robot_force(self, t_s: float, state: Array, a_low: Array) -> Array:
        """The force sent to the virtual model given the low-level action (gp-q: itself)."""
        return a_low

    def _require(self) -> tuple[CollaborativeTask, ArmKinematics, GPQAgent, ImpedanceReference]:
        if (
            self.task_ is None
            or self._kinematics is None
            or self.agent_ is None
            or self._reference is None
        ):
            raise LearnerError(f"learner {self.name!r} used before reset()")
        return self.task_, self._kinematics, self.agent_, self._reference

    def observe(self, obs: Observation) -> None:
        task, kin, agent, reference = self._require()
        q = np.asarray(obs.q_rad, dtype=np.float64)
        qd = np.asarray(obs.qd_rad_s, dtype=np.float64)
        wrench = np.asarray(obs.wrench_ee_N, dtype=np.float64)
        if q.shape != (7,) or qd.shape != (7,) or wrench.shape != (6,):
            raise LearnerError(
                f"{self.name}: observation at t={obs.t_s} has q {q.shape}, qd {qd.shape}, "
                f"wrench {wrench.shape}; expected (7,), (7,), (6,)"
            )
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(wrench))):
            raise LearnerError(f"{self.name}: observation at t={obs.t_s} contains NaN or inf")
        p, _, jac = kin.pose_and_jacobian(q)
        state = np.concatenate([p, jac[:3] @ qd])
        a_h = wrench[:3]
        r_task = task.r_task(state)
        self.episode_return_ += r_task - self.settings.beta * float(a_h @ a_h)
        a_low = agent.step(state, a_h, r_task) if self._low_level_on() else np.zeros(3)
        self.last_action_ = np.asarray(self._robot_force(float(obs.t_s), state, a_low))
        self._plan = reference.advance(float(obs.t_s), q, state, self.last_action_ + a_h)
        self.plan_version_ += 1
        self._last_t = float(obs.t_s)

    def plan(self) -> Trajectory:
        if self._plan is None:
            raise LearnerError(f"learner {self.name!r} used before reset()")
        return self._plan

    def act(self, obs: Observation) -> Array | None:
        self._require()
        if self._last_t is None or float(obs.t_s) != self._last_t:
            self.observe(obs)
        return self.last_action_.copy()

    def state_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "name": self.name,
            "coast_steps": self.coast_steps,
            "max_speed_m_s": self.max_speed_m_s,
            "min_height_m": self.min_height_m,
            "theta": None if self.theta_ is None else [float(v) for v in self.theta_],
            "episode": self.episode_,
            "human_weight_decay": self.human_weight_decay,
            "robot_force_N": [float(v) for v in self.last_action_],
        }
        if self.agent_ is not None:
            out["gp_q"] = self.agent_.state_dict()
        if self._reference is not None:
            out["worst_ik_error_m"] = self._reference.worst_ik_error_m_
        return out


class GPQLearner(CollaborativeRLLearner):
    """`gp-q` (see the module docstring)."""

    name = "gp-q"

    def __init__(self, combine: str = "reward-shaping", **params: Any) -> None:
        super().__init__(combine=combine, **params)
