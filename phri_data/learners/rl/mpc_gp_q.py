"""`mpc` and `mpc-gp-q`: iLQR-MPC guidance on the collaborative tasks, alone and for the GP-Q agent.

Learning from human physical control as issue 14 of this toolkit states it: a receding-horizon
iLQR on the virtual impedance model (`phri_data.planning.mpc.ImpedanceMPC`) gives at every RL
step (dt = 0.1 s) the near-optimal impedance action g(t) (3,) N, the total force a_r + a_h on the
model that it wants, with the human's force held at its Kalman prediction â_h over the horizon;
the robot's share of it is g − â_h. The RL agent's framework is that of Ghadirzadeh, Bütepage,
Maki, Kragic & Björkman (IROS 2016): GP action values, the human's action predicted, the robot's
chosen in a bounded region around a guide (`phri_data.learners.rl.agent`).

``mpc`` (MPC alone): a_r = g(t) − â_h, the MPC's first optimal robot force (within ±30 N per axis
by the solver's box): g is the total, the robot supplies what the person is not predicted to.
Nothing is learnt; no random draws. ``theta_`` = [1, 0] (no human term).

``mpc-gp-q``: the GP-Q agent (`GPQAgent`, every mechanism unchanged but two hooks) with
* the g(t)-centred bound: candidates on a ``levels``³ grid over a_r ∈ [g − â_h − ξ_r,
  g − â_h + ξ_r] per axis (half-width ξ_r = ``xi_r_N``), within ±max_robot_force_N. The issue
  writes a_h in the centre; here it is â_h, the force the person is predicted to apply while a_r
  acts, the one the MPC held;
* the shaped reward. The issue writes it in cost form, r = r_t − β r_h, minimised, with
  r_t = (x − x_d)ᵀQ₁(x − x_d) + ẋᵀQ₂ẋ (a penalty ≥ 0: the MPC's state cost, Q₁ = q_pos I,
  Q₂ = q_vel I) and r_h = η f_h·g/‖g‖ (N: the human force's component along the guidance, η
  dimensionless). The agent works in reward form (Q a return, maximised, like `gp-q`), so its
  reward of the transition into state s with measured human force a_h is R = −r_t(s) +
  β η a_h·g/‖g‖, g the guidance under which the transition's action was chosen (r_h = 0 when
  ‖g‖ < 1e-9 N); a_r* = argmax_a Q(s, â_h, a) over the candidates is the issue's argmin of the
  cost-form Q. The session's r_task (−‖p − goal‖ − 0.1) is not used. Against a person who pulls
  like a spring of stiffness K to the goal, R = −q_pos d² + βηK d peaks at the distance
  d* = βηK / (2 q_pos) from the goal, so β must stay small: the default puts d* at 2.5 cm for the
  tasks' reference human (K = 50 N/m), half the goal tolerance; β = 0.02 put it at 0.5 m, and
  the agent learnt to hold the arm there;
* pre-training (the issue's Algorithm 1, "HITL robot learning"): inside `reset` of episode 0 the
  MPC runs whole episodes (task duration) on the task's model — `CollaborativeTask.step` with the
  task's reference human `CollaborativeTask.human_force` (a spring-damper to the task's hand
  reference), from the arm's start — choosing the bound's centre g − â_h, or with probability ε a
  uniform candidate, while the agent learns Q from the transitions (Q-learning is off-policy:
  targets take the max over the candidates), until Q converges or ``pretrain_episodes`` episodes
  have run. Converged: after an episode, max |Q_k(Z) − Q_{k−1}(Z)| ≤ ``pretrain_tol`` ·
  max(1, max |Q_k(Z)|) over the probe set Z (every fourth GP input of the first pre-training
  episode). Letting the agent's own greedy choice act in pre-training instead trapped it: the
  states it visited early, 0.2 m from the goal, kept a higher Q than the goal it had never seen.
  Draws come from the learner's generator, so pre-training is the same for the same seed
  (80–100 agent steps of 1–3 ms an episode; on reach and transport it converges after five
  episodes, 1–1.5 s in `reset`).

Episodes (`LearnerContext.episode`): with ``episode > 0`` on the same task, ``mpc-gp-q`` keeps
its agent (GP dictionary and Q function, running reward mean, the pre-training result) and
starts the new episode with the filter at rest and no MPC warm start
(`GPQAgent.start_episode`); β of episode e is β·human_weight_decay^e where the session plumbing
has that setting (as `gp-q`). With ``episode == 0`` (or another task) it forgets everything and
pre-trains again. ``mpc`` learns nothing, so every reset starts afresh.

Per interaction sample the session plumbing is `gp-q`'s (`CollaborativeRLLearner`: state from
FK and the Jacobian, a_h the sample's mean human force, `ImpedanceReference` to a joint plan).
``theta_`` = [1, β] (β in N⁻¹ here), fixed. Applies to ``collaborative`` tasks only.

Parameters: the MPC's horizon = 20, q_pos = 1 m⁻², q_vel = 2 (s/m)², r_robot = 1e-3 N⁻²,
r_human = 1e-3 N⁻², terminal_scale = 10 (`phri_data.planning.mpc`); coast_steps, max_speed_m_s,
min_height_m (as `gp-q`); ``mpc-gp-q`` also xi_r_N = 3 N, eta = 1, beta = 1e-3 N⁻¹,
pretrain_episodes = 10, pretrain_tol = 0.05, and the GP-Q settings gamma, learning_rate,
epsilon, levels, budget, novelty_tol, signal_std, noise_std (defaults as `gp-q`). The paper
family gives none of these numbers: they are this toolkit's choice. ξ_r = 3 N (a tenth of the
force limit): on the task model with 2 N human noise, ξ_r = 5 N left the reach 6 % of its length
from the goal after each episode, 3 N 3 %, 2 N 2 % (MPC alone: 0.7 %), while in closed loop with
the MuJoCo arm and the `rational` human 3 N did better than 2 N.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError, PlanningError
from phri_data.learners.base import LearnerContext
from phri_data.learners.rl.agent import GPQAgent, GPQSettings
from phri_data.learners.rl.gp_q import (
    GPQ_FLOAT_SETTINGS,
    GPQ_INT_SETTINGS,
    CollaborativeRLLearner,
    Number,
    gpq_settings,
)
from phri_data.learners.rl.params import as_float, as_int
from phri_data.planning.mpc import MAX_HORIZON, ImpedanceMPC, MPCSolution, MPCWeights
from phri_data.tasks.collaborative import CollaborativeTask

Array = NDArray[np.float64]

MIN_GUIDANCE_N: Final = 1e-9
"""Below this ‖g‖ (N) the guidance has no direction and r_h = 0."""
MAX_XI_R_N: Final = 1e3
"""Largest bound half-width ξ_r (N); the bound is cut to ±max_robot_force_N anyway."""
MAX_ETA: Final = 1e3
MAX_PRETRAIN_EPISODES: Final = 1000
"""Pre-training episodes at most (~0.3 s each on the default horizon: ~5 min)."""
PROBE_STRIDE: Final = 4
"""Every fourth GP input of the first pre-training episode is a convergence probe."""
MPC_GPQ_SETTINGS: Final = (
    "gamma",
    "learning_rate",
    "epsilon",
    "levels",
    "budget",
    "novelty_tol",
    "signal_std",
    "noise_std",
)
"""`GPQSettings` fields `mpc-gp-q` takes (α, λ, σ_min and the combination mode do not apply)."""
GPQ_KEYS: Final = frozenset({"combine", *GPQ_FLOAT_SETTINGS, *GPQ_INT_SETTINGS})


class MPCGuidedAgent(GPQAgent):
    """The GP-Q agent with the g(t)-centred bound and the shaped reward of the module docstring;
    with ``learn=False`` it follows the MPC (the `mpc` learner: no GP, no draws)."""

    def __init__(
        self,
        settings: GPQSettings,
        mpc: ImpedanceMPC,
        *,
        xi_r_N: float = 3.0,
        eta: float = 1.0,
        learn: bool = True,
    ) -> None:
        super().__init__(settings)
        self.mpc = mpc
        self.xi_r_N = float(xi_r_N)
        self.eta = float(eta)
        self.learn = learn
        self.g_: Array | None = None
        self._g_prev: Array | None = None
        self.last_solution_: MPCSolution | None = None
        self.last_input_: Array | None = None

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self._restart()

    def start_episode(self, rng: np.random.Generator) -> None:
        super().start_episode(rng)
        self._restart()

    def _restart(self) -> None:
        self.mpc.reset()
        self.g_ = None
        self._g_prev = None
        self.last_solution_ = None
        self.last_input_ = None

    def _bound(self, state: Array, a_hat: Array, sigma: Array) -> tuple[Array, Array, Array]:
        """Centre g − â_h and box ±ξ_r around it (within ±max_force_N); solves the MPC."""
        limit = self.settings.max_force_N
        self._g_prev = self.g_
        solution = self.mpc.solve(state, a_hat)
        self.last_solution_ = solution
        self.g_ = solution.g_N
        centre = np.clip(solution.g_N - a_hat, -limit, limit)
        lo = np.clip(centre - self.xi_r_N, -limit, limit)
        hi = np.clip(centre + self.xi_r_N, -limit, limit)
        return centre, lo, hi

    def _reward(self, state: Array, a_h: Array, r_task: float) -> float:
        """R = −r_t(s) + β η a_h·g/‖g‖ (the module docstring; r_task is not used)."""
        mpc = self.mpc
        r_t = mpc.weights.state_cost(state[:3] - mpc.goal_m, state[3:])
        g = self._g_prev
        norm = 0.0 if g is None else float(np.linalg.norm(g))
        r_h = self.eta * float(a_h @ g) / norm if g is not None and norm >= MIN_GUIDANCE_N else 0.0
        return -r_t + self.settings.beta * r_h

    def step(self, state: Array, a_h_N: Array, r_task: float) -> Array:
        if self.learn:
            action = super().step(state, a_h_N, r_task)
            self.last_input_ = None if self._z_prev is None else self._z_prev.copy()
            return action
        if self._rng is None:
            raise LearnerError("mpc used before reset()")
        state = np.asarray(state, dtype=np.float64)
        a_h = np.asarray(a_h_N, dtype=np.float64)
        if state.shape != (6,) or not np.all(np.isfinite(state)):
            raise LearnerError(f"mpc: state must be finite (6,), got {state!r}")
        self.predictor.update(a_h)
        a_hat, sigma = self.predictor.predict()
        centre, _, _ = self._bound(state, a_hat, sigma)
        self.n_steps_ += 1
        self.last_action_ = centre.copy()
        self.last_bound_ = (centre.copy(), centre.copy())
        self.last_prediction_ = (a_hat, sigma)
        self.last_choice_ = "mpc"
        return self.last_action_.copy()

    def state_dict(self) -> dict[str, Any]:
        out = super().state_dict()
        if not self.learn:
            out.pop("gp")
        w = self.mpc.weights
        sol = self.last_solution_
        out["mpc"] = {
            "horizon": self.mpc.horizon,
            "weights": {k: getattr(w, k) for k in w.__dataclass_fields__},
            "xi_r_N": self.xi_r_N,
            "eta": self.eta,
            "guidance_N": None if self.g_ is None else [float(v) for v in self.g_],
            "predicted_cost": None if sol is None else sol.cost,
            "iterations": None if sol is None else sol.iterations,
        }
        return out


@dataclass(frozen=True)
class PretrainResult:
    """What pre-training did: episodes run, whether Q converged, the Q change after each
    episode from the second on (units of Q), the summed reward of each episode and the EE's
    final distance to the goal (m) in each."""

    episodes: int
    converged: bool
    q_change: tuple[float, ...]
    returns: tuple[float, ...]
    final_distance_m: tuple[float, ...]

    def as_dict(self) -> dict[str, Any]:
        return {
            "episodes": self.episodes,
            "converged": self.converged,
            "q_change": list(self.q_change),
            "returns": list(self.returns),
            "final_distance_m": list(self.final_distance_m),
        }


def model_episode(
    agent: MPCGuidedAgent | GPQAgent,
    task: CollaborativeTask,
    start: Array,
    *,
    noise_N: float = 0.0,
    noise_rng: np.random.Generator | None = None,
) -> tuple[float, float, list[Array]]:
    """One episode (task.n_steps RL steps) of `agent` on the task's model with its reference
    human, from state `start` (6,): returns the summed reward, the final EE distance to the goal
    (m) and the GP inputs of the actions taken (the reward sum is 0 for an agent that does not
    learn). The human's force at step k is
    human_force(s_k, k dt) (+ N(0, noise_N²) per axis from noise_rng); the agent sees the force
    of the step just finished, as in a session. Call `reset` or `start_episode` first."""
    state = np.array(start, dtype=np.float64)
    a_h = np.zeros(3)
    total = 0.0
    inputs: list[Array] = []
    for k in range(task.n_steps):
        a_r = agent.step(state, a_h, task.r_task(state))
        if k > 0:
            total += agent.last_reward_
        z_prev = getattr(agent, "last_input_", None)
        if z_prev is not None:
            inputs.append(z_prev)
        a_h = task.human_force(state, k * task.rl_dt_s)
        if noise_N > 0.0 and noise_rng is not None:
            a_h = a_h + noise_rng.normal(0.0, noise_N, 3)
        state = task.step(state, a_r, a_h)
    dist = float(np.linalg.norm(state[:3] - np.asarray(task.goal_pos_world_m)))
    return total, dist, inputs


def pretrain(
    agent: MPCGuidedAgent,
    task: CollaborativeTask,
    start: Array,
    rng: np.random.Generator,
    *,
    max_episodes: int = 10,
    tol: float = 0.05,
) -> PretrainResult:
    """Algorithm 1's pre-training (the module docstring) of a freshly reset learning agent."""
    probe: Array | None = None
    q_before: Array | None = None
    changes: list[float] = []
    returns: list[float] = []
    dists: list[float] = []
    converged = False
    own = agent.settings
    # the MPC acts (the bound's centre; ε-exploration over the candidates), Q learns off-policy
    agent.settings = dataclasses.replace(own, combine="control-sharing", share_probability=1.0)
    try:
        for episode in range(max_episodes):
            if episode > 0:
                agent.start_episode(rng)
            total, dist, inputs = model_episode(agent, task, start)
            returns.append(total)
            dists.append(dist)
            if probe is None:
                probe = np.array(inputs[::PROBE_STRIDE])
            q_now = agent.gp.predict_mean(probe)
            if q_before is not None:
                change = float(np.max(np.abs(q_now - q_before)))
                changes.append(change)
                if change <= tol * max(1.0, float(np.max(np.abs(q_now)))):
                    converged = True
                    break
            q_before = q_now
    finally:
        agent.settings = own
    return PretrainResult(len(returns), converged, tuple(changes), tuple(returns), tuple(dists))


class MPCLearner(CollaborativeRLLearner):
    """`mpc` (the module docstring); `MPCGPQLearner` adds the GP-Q agent and pre-training."""

    name = "mpc"
    learns = False
    gpq_keys: tuple[str, ...] = ()
    extra_settings: tuple[str, ...] = ()  # type: ignore[assignment]  # gp-q's settings do not apply

    def __init__(
        self,
        horizon: int | str = 20,
        q_pos: Number = 1.0,
        q_vel: Number = 2.0,
        r_robot: Number = 1e-3,
        r_human: Number = 1e-3,
        terminal_scale: Number = 10.0,
        coast_steps: int | str = 2,
        max_speed_m_s: Number = 0.5,
        min_height_m: Number = 0.05,
        **gpq_params: Any,
    ) -> None:
        allowed = {*self.gpq_keys, "beta"} if self.learns else set()
        unknown = sorted(set(gpq_params) & (GPQ_KEYS - allowed))
        if unknown:  # a gp-q setting that does not apply here; others go to the plumbing
            raise LearnerError(f"{self.name}: unknown parameter {unknown[0]!r}")
        super().__init__(
            coast_steps=coast_steps,
            max_speed_m_s=max_speed_m_s,
            min_height_m=min_height_m,
            **gpq_params,
        )
        n = self.name
        self.horizon = as_int(n, "horizon", horizon)
        if not 1 <= self.horizon <= MAX_HORIZON:
            raise LearnerError(f"{n}: horizon must be in [1, {MAX_HORIZON}], got {horizon!r}")
        try:
            self.weights = MPCWeights(
                q_pos=as_float(n, "q_pos", q_pos),
                q_vel=as_float(n, "q_vel", q_vel),
                r_robot=as_float(n, "r_robot", r_robot),
                r_human=as_float(n, "r_human", r_human),
                terminal_scale=as_float(n, "terminal_scale", terminal_scale),
            )
        except PlanningError as err:
            raise LearnerError(f"{n}: {err}") from err
        self.xi_r_N = 3.0
        self.eta = 1.0
        self.pretrain_episodes = 0
        self.pretrain_tol = 0.05
        self.pretrain_: PretrainResult | None = None
        self.episode_ = 0
        self._agent_task: str | None = None

    def reset(self, context: LearnerContext, rng: np.random.Generator) -> None:
        """Start an episode (the module docstring: what ``context.episode`` keeps). The session
        plumbing is `CollaborativeRLLearner`'s; the agent is this learner's own."""
        task = self._collaborative_task(context)
        carried = self.agent_ if self.learns and self._agent_task == task.name else None
        self.task_ = task
        self.settings = gpq_settings(
            self.name, float(task.max_robot_force_N), float(task.rl_dt_s), **self._gpq_params
        )
        reference = self._new_reference(task)
        self._plan = reference.reset()
        self.theta_ = np.array([1.0, self.settings.beta if self.learns else 0.0])
        self.plan_version_ = 1
        self.deformed_ = None
        self._last_t = None
        self.last_action_ = np.zeros(3)
        self.episode_ = context.episode
        if context.episode > 0 and isinstance(carried, MPCGuidedAgent):
            decay = self.human_weight_decay**context.episode
            self.settings = dataclasses.replace(self.settings, beta=self.settings.beta * decay)
            carried.settings = self.settings
            carried.start_episode(rng)
            return
        self.agent_ = None  # a failed pre-training leaves no half-trained agent
        start = task.initial_state()
        start[:3] = reference.start_pos_m  # the arm's FK start (≤ 1 mm from the task's)
        self.agent_ = self.model_agent(task, rng, start)
        self._agent_task = task.name

    def model_agent(
        self, task: CollaborativeTask, rng: np.random.Generator, start: Array
    ) -> MPCGuidedAgent:
        """A fresh agent of this learner for `task` (its settings, force limit and step), reset
        with rng and, for ``mpc-gp-q``, pre-trained from state `start` (6,) (``pretrain_``);
        no arm is needed (`reset` and `model_iteration_curve` use it)."""
        self.settings = gpq_settings(
            self.name, float(task.max_robot_force_N), float(task.rl_dt_s), **self._gpq_params
        )
        mpc = ImpedanceMPC.for_task(task, self.weights, horizon=self.horizon)
        agent = MPCGuidedAgent(
            self.settings, mpc, xi_r_N=self.xi_r_N, eta=self.eta, learn=self.learns
        )
        agent.reset(rng)
        self.pretrain_ = None
        if self.learns:
            self.pretrain_ = pretrain(
                agent, task, start, rng, max_episodes=self.pretrain_episodes, tol=self.pretrain_tol
            )
            agent.start_episode(rng)
        return agent

    def state_dict(self) -> dict[str, Any]:
        out = super().state_dict()
        if "gp_q" in out:
            out["agent"] = out.pop("gp_q")
        out["pretrain"] = None if self.pretrain_ is None else self.pretrain_.as_dict()
        return out


class MPCGPQLearner(MPCLearner):
    """`mpc-gp-q` (the module docstring)."""

    name = "mpc-gp-q"
    learns = True
    gpq_keys = MPC_GPQ_SETTINGS
    extra_settings = MPC_GPQ_SETTINGS

    def __init__(
        self,
        xi_r_N: Number = 3.0,
        eta: Number = 1.0,
        beta: Number = 1e-3,
        pretrain_episodes: int | str = 10,
        pretrain_tol: Number = 0.05,
        **params: Any,
    ) -> None:
        super().__init__(beta=beta, **params)
        n = self.name
        self.xi_r_N = as_float(n, "xi_r_N", xi_r_N)
        self.eta = as_float(n, "eta", eta)
        self.pretrain_episodes = as_int(n, "pretrain_episodes", pretrain_episodes)
        self.pretrain_tol = as_float(n, "pretrain_tol", pretrain_tol)
        if not 0.0 < self.xi_r_N <= MAX_XI_R_N:
            raise LearnerError(f"{n}: xi_r_N must be in (0, {MAX_XI_R_N:g}] N, got {xi_r_N!r}")
        if not 0.0 <= self.eta <= MAX_ETA:
            raise LearnerError(f"{n}: eta must be in [0, {MAX_ETA:g}], got {eta!r}")
        if not 1 <= self.pretrain_episodes <= MAX_PRETRAIN_EPISODES:
            raise LearnerError(
                f"{n}: pretrain_episodes must be in [1, {MAX_PRETRAIN_EPISODES}], "
                f"got {pretrain_episodes!r}"
            )
        if not (math.isfinite(self.pretrain_tol) and 0.0 < self.pretrain_tol <= 1.0):
            raise LearnerError(f"{n}: pretrain_tol must be in (0, 1], got {pretrain_tol!r}")
