"""`hierarchical`: a DMP motion policy optimised by PoWER over a `gp-q` low level.

High level. A 3-D DMP (`DMP`, Ijspeert et al. 2013: α_y = 25, β_y = α_y/4, α_x = ln 100,
10 basis functions) from the EE start position to the task's goal position, duration
τ = ``tau_fraction`` · task duration (default 0.8: 8 s on transport, 6.4 s on reach), is the
nominal EE path. The robot tracks it with the force a_DMP = K_r (y(t) − p) + D_r (ẏ(t) − v),
K_r = ``kp_N_per_m`` = 100 N/m, D_r = ``kd_Ns_per_m`` = 10 N·s/m (with the virtual M = 2 kg,
D = 20 N·s/m: ζ ≈ 1.1), each axis clipped to ±max_robot_force_N (30 N).

Episodes. In the first episode (a lone session, or episode 0 of a campaign) `reset` clears all
learnt state and PoWER (Kober & Peters
2009; `power_optimise`: 30 iterations × 8 rollouts, importance sampling over the best 10,
exploration σ = ``sigma`` = 30 in DMP weight units: a largest path change of 3–11 cm, median 6 cm,
on transport) runs inside `reset`, on simulated rollouts of the task's own point-mass model:
`CollaborativeTask.step` (the virtual impedance model) with its reference human
`CollaborativeTask.human_force` (a spring-damper to the task's hand reference, applied row-wise to
the batch of rollouts), return Σ_t r_task(s_{t+1}) − β r_human(a_h,t) (the low level's shaped
reward, β = 0.005 N⁻²), no arm needed (241 rollouts, ~0.4–0.5 s per `reset` on one loaded core).
The session's simulated human (e.g. `rational`: thresholds, delay, noise, fatigue) differs from
that model; the low level adapts to the real one online. The rollouts draw from the learner's
generator before the low level does.

Learning over episodes (the framework's Algorithm 1, with the human in the loop). In a campaign
(`LearnerContext.episode`), the first ``high_level_episodes`` = H₁ episodes are PoWER rollouts
on the simulated arm with the simulated human: each executes the DMP weights θ + ε, ε ~ N(0,
σ² I) drawn at its reset, with the low level off (a_q = 0, no GP update), and the next reset
adds (θ + ε, the episode's shaped return) to PoWER's memory and updates θ (`power_step`, the
same importance-sampled update over the best ``n_best``). The later episodes execute θ with the
GP-Q low level on, its Q function carried from episode to episode. H₁ = 0 (the default) gives
the lone-session behaviour in every episode, with the low level carried.

Low level. The `gp-q` core (every default of `phri_data.learners.rl.agent`) chooses a_q inside
its prediction-based bound [α â_h − λσ, α â_h + λσ]; the force sent to the virtual model is
a_r = clip(a_DMP + a_q, ±max_robot_force_N) per axis (the bound constrains a_q; the agent's
``last_action_`` is a_q, the learner's ``last_action_`` is a_r).

``theta_`` = [1, β], the fixed trade-off (not learnt). Parameters: those of `gp-q`, plus
tau_fraction = 0.8, n_basis = 10, sigma = 30, n_iterations = 30, rollouts_per_iteration = 8,
n_best = 10, kp_N_per_m = 100, kd_Ns_per_m = 10, high_level_episodes = 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError
from phri_data.learners.rl.dmp import DMP
from phri_data.learners.rl.gp_q import CollaborativeRLLearner, Number
from phri_data.learners.rl.params import as_float, as_int
from phri_data.learners.rl.power import PoWERResult, power_optimise, power_step
from phri_data.tasks.collaborative import CollaborativeTask, impedance_step

Array = NDArray[np.float64]

MIN_TAU_FRACTION = 0.05
"""Shortest DMP, as a fraction of the task duration (0.4–0.5 s, four RL steps)."""
MAX_SIGMA = 1e3
"""Largest PoWER exploration (DMP weight units): the default 30 moves the path 3–11 cm, 1e3
about 1–4 m, past the arm's reach."""
MAX_KP_N_PER_M, MAX_KD_NS_PER_M = 1e4, 1e3
"""Tracking gains (N/m, N·s/m) up to the simulated humans' spring and damper limits; the force
is clipped to ±30 N anyway."""
MAX_HIGH_LEVEL_EPISODES = 1000
"""Most high-level PoWER episodes (the campaign bound)."""
MAX_COUNTS = {"n_basis": 100, "n_iterations": 1000, "rollouts_per_iteration": 100, "n_best": 1000}
"""Integer settings' upper bounds: PoWER runs n_iterations × rollouts_per_iteration rollouts in
`reset` (the default 30 × 8 takes ~0.5 s, the bound ~200 s); n_basis DMP weights per axis."""


def batch_human_force(task: CollaborativeTask, states: Array, t_s: float) -> Array:
    """`CollaborativeTask.human_force` for a batch of states (K, 6): forces (K, 3) N."""
    hand, hand_vel = task.hand_reference(np.array([t_s], dtype=np.float64))
    force = task.human_stiffness_N_per_m * (hand[0] - states[:, :3])
    force = force + task.human_damping_Ns_per_m * (hand_vel[0] - states[:, 3:])
    norm = np.linalg.norm(force, axis=1, keepdims=True)
    scale = np.minimum(1.0, task.max_human_force_N / np.maximum(norm, 1e-300))
    out: Array = force * scale
    return out


def tracking_force(
    pos: Array, vel: Array, ref_pos: Array, ref_vel: Array, kp: float, kd: float, limit: float
) -> Array:
    """PD force (…, 3) N toward the DMP reference, clipped to ±limit per axis."""
    out: Array = np.clip(kp * (ref_pos - pos) + kd * (ref_vel - vel), -limit, limit)
    return out


class HierarchicalLearner(CollaborativeRLLearner):
    """`hierarchical` (see the module docstring)."""

    name = "hierarchical"

    def __init__(
        self,
        tau_fraction: Number = 0.8,
        n_basis: int | str = 10,
        sigma: Number = 30.0,
        n_iterations: int | str = 30,
        rollouts_per_iteration: int | str = 8,
        n_best: int | str = 10,
        kp_N_per_m: Number = 100.0,
        kd_Ns_per_m: Number = 10.0,
        high_level_episodes: int | str = 0,
        **params: Any,
    ) -> None:
        super().__init__(**params)
        n = self.name
        self.tau_fraction = as_float(n, "tau_fraction", tau_fraction)
        self.n_basis = as_int(n, "n_basis", n_basis)
        self.sigma = as_float(n, "sigma", sigma)
        self.n_iterations = as_int(n, "n_iterations", n_iterations)
        self.rollouts_per_iteration = as_int(n, "rollouts_per_iteration", rollouts_per_iteration)
        self.n_best = as_int(n, "n_best", n_best)
        self.kp_N_per_m = as_float(n, "kp_N_per_m", kp_N_per_m)
        self.kd_Ns_per_m = as_float(n, "kd_Ns_per_m", kd_Ns_per_m)
        self.high_level_episodes = as_int(n, "high_level_episodes", high_level_episodes)
        if not 0 <= self.high_level_episodes <= MAX_HIGH_LEVEL_EPISODES:
            raise LearnerError(
                f"{n}: high_level_episodes must be in [0, {MAX_HIGH_LEVEL_EPISODES}], "
                f"got {high_level_episodes!r}"
            )
        if not MIN_TAU_FRACTION <= self.tau_fraction <= 10.0:
            raise LearnerError(
                f"{n}: tau_fraction must be in [{MIN_TAU_FRACTION}, 10], got {tau_fraction!r}"
            )
        for key, high in (("sigma", MAX_SIGMA), ("kp_N_per_m", MAX_KP_N_PER_M)):
            if not 0 < getattr(self, key) <= high:
                raise LearnerError(
                    f"{n}: {key} must be in (0, {high:g}], got {getattr(self, key)!r}"
                )
        if not 0 <= self.kd_Ns_per_m <= MAX_KD_NS_PER_M:
            raise LearnerError(
                f"{n}: kd_Ns_per_m must be in [0, {MAX_KD_NS_PER_M:g}], got {kd_Ns_per_m!r}"
            )
        for key, top in MAX_COUNTS.items():
            if not 1 <= getattr(self, key) <= top:
                raise LearnerError(f"{n}: {key} must be in [1, {top}], got {getattr(self, key)!r}")
        self.dmp_: DMP | None = None
        self.weights_: Array | None = None
        """The DMP weights (n_basis, 3) executed this episode."""
        self.mean_weights_: Array | None = None
        """PoWER's current θ (n_basis, 3); ``weights_`` minus this episode's exploration."""
        self.power_: PoWERResult | None = None
        self.high_level_ = False
        """Whether this episode is a high-level PoWER rollout (low level off)."""
        self._rollouts: tuple[list[Array], list[float]] = ([], [])
        self._ref_pos = np.zeros((0, 3))
        self._start_pos = np.zeros(3)
        self._goal_pos = np.zeros(3)
        self._ref_vel = np.zeros((0, 3))

    def _reset_high_level(
        self, task: CollaborativeTask, rng: np.random.Generator, episode: int
    ) -> None:
        if episode > 0 and self.mean_weights_ is not None and self.weights_ is not None:
            self._next_episode(rng, episode)
            return
        n_samples = task.n_steps + 1
        self.dmp_ = DMP(
            self.tau_fraction * task.duration_s, task.rl_dt_s, n_samples, n_basis=self.n_basis
        )
        start = task.initial_state()
        if self._reference is not None:  # the FK start of the arm (≤ 1 mm from the task's)
            start[:3] = self._reference.start_pos_m
        goal = np.asarray(task.goal_pos_world_m, dtype=np.float64)
        dmp = self.dmp_

        def returns_of(weights: Array) -> Array:
            pos, vel = dmp.rollout(weights, start[:3], goal)
            return self._model_returns(task, start, pos, vel)

        self.power_ = power_optimise(
            returns_of,
            np.zeros((self.n_basis, 3)),
            self.sigma,
            rng,
            n_iterations=self.n_iterations,
            rollouts_per_iteration=self.rollouts_per_iteration,
            n_best=self.n_best,
        )
        self.mean_weights_ = self.power_.theta
        self._rollouts = ([], [])
        self._start_pos, self._goal_pos = start[:3], goal
        self._execute(rng, episode)

    def _next_episode(self, rng: np.random.Generator, episode: int) -> None:
        """PoWER's update from the last episode if it was a rollout, then this episode's."""
        if self.high_level_ and self.mean_weights_ is not None and self.weights_ is not None:
            thetas, returns = self._rollouts
            thetas.append(self.weights_.copy())
            returns.append(self.last_episode_return_)
            self.mean_weights_, kept, kept_returns = power_step(
                self.mean_weights_, thetas, returns, n_best=self.n_best
            )
            self._rollouts = (kept, kept_returns)
        self._execute(rng, episode)

    def _execute(self, rng: np.random.Generator, episode: int) -> None:
        """Choose this episode's DMP weights (θ, plus exploration on a rollout) and path."""
        if self.dmp_ is None or self.mean_weights_ is None:
            raise LearnerError(f"learner {self.name!r} used before reset()")
        self.high_level_ = episode < self.high_level_episodes
        self.weights_ = self.mean_weights_.copy()
        if self.high_level_:
            self.weights_ += rng.normal(0.0, self.sigma, size=self.weights_.shape)
        self._ref_pos, self._ref_vel = self.dmp_.rollout(
            self.weights_, self._start_pos, self._goal_pos
        )

    def _low_level_on(self) -> bool:
        return not self.high_level_

    def _model_returns(
        self, task: CollaborativeTask, start: Array, ref_pos: Array, ref_vel: Array
    ) -> Array:
        """Shaped returns (K,) of rollouts of the task's point-mass model with its reference
        human, the robot tracking DMP references (K, T, 3)."""
        k_roll = ref_pos.shape[0]
        states = np.tile(start, (k_roll, 1))
        goal = np.asarray(task.goal_pos_world_m, dtype=np.float64)
        beta = self.settings.beta
        total = np.zeros(k_roll)
        for k in range(task.n_steps):
            a_r = tracking_force(
                states[:, :3],
                states[:, 3:],
                ref_pos[:, k],
                ref_vel[:, k],
                self.kp_N_per_m,
                self.kd_Ns_per_m,
                task.max_robot_force_N,
            )
            a_h = batch_human_force(task, states, k * task.rl_dt_s)
            states = impedance_step(
                states, a_r + a_h, task.mass_kg, task.damping_Ns_per_m, task.rl_dt_s
            )
            dist = np.linalg.norm(states[:, :3] - goal, axis=1)
            total += -dist - task.time_penalty - beta * np.sum(a_h * a_h, axis=1)
        return total

    def reference_at(self, t_s: float) -> tuple[Array, Array]:
        """The optimised DMP position and velocity (3,) at session time t_s (held at the end)."""
        if self.dmp_ is None:
            raise LearnerError(f"learner {self.name!r} used before reset()")
        t = self.dmp_.t_s
        pos = np.array([np.interp(t_s, t, self._ref_pos[:, d]) for d in range(3)])
        vel = np.array([np.interp(t_s, t, self._ref_vel[:, d]) for d in range(3)])
        if t_s >= t[-1]:
            vel = np.zeros(3)
        return pos, vel

    def _robot_force(self, t_s: float, state: Array, a_low: Array) -> Array:
        pos, vel = self.reference_at(t_s)
        limit = self.settings.max_force_N
        a_dmp = tracking_force(
            state[:3], state[3:], pos, vel, self.kp_N_per_m, self.kd_Ns_per_m, limit
        )
        out: Array = np.clip(a_dmp + a_low, -limit, limit)
        return out

    def state_dict(self) -> dict[str, Any]:
        out = super().state_dict()
        out["dmp"] = {
            "tau_fraction": self.tau_fraction,
            "n_basis": self.n_basis,
            "kp_N_per_m": self.kp_N_per_m,
            "kd_Ns_per_m": self.kd_Ns_per_m,
            "weights": None if self.weights_ is None else self.weights_.tolist(),
        }
        out["power"] = {
            "sigma": self.sigma,
            "n_iterations": self.n_iterations,
            "rollouts_per_iteration": self.rollouts_per_iteration,
            "n_best": self.n_best,
            "initial_return": None if self.power_ is None else self.power_.initial_return,
            "final_return": None if self.power_ is None else self.power_.final_return,
            "high_level_episodes": self.high_level_episodes,
            "high_level": self.high_level_,
            "episode_rollouts": len(self._rollouts[0]),
        }
        return out
