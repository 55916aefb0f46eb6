"""GP-Q: Q-learning with a sparse online GP Q function and prediction-based action selection.

The arm-free core of the `gp-q` learner (`phri_data.learners.rl.gp_q`), one `step` per RL step.

Q-learning with a GP (reward form: Q is a return, actions maximise it) as in GP-Q of
Chowdhary et al. (2014), "Off-policy reinforcement learning with Gaussian processes", with the
budgeted sparse online GP of Csató & Opper (2002) (`SparseOnlineGP`; the dictionary/ALD idea of
Engel, Mannor & Meir's GPTD, ICML 2003/2005), applied to physical collaboration as in
Ghadirzadeh, Bütepage, Maki, Kragic & Björkman (IROS 2016), "A sensorimotor reinforcement
learning framework for physical human-robot interaction" (GP action values, the human's action
predicted and the robot's chosen in a bounded region around the prediction).

GP input z = [p (3) m, v (3) m/s, â_h (3) N, a (3) N] (EE position and velocity, predicted
human force, robot force), SE-ARD kernel with length scales 0.25 m, 0.25 m/s, 10 N, 5 N.

Each step at state s_t with measured human force a_h,t (mean of the sample just finished):
1. Kalman prediction (`HumanActionPredictor`): â_h, σ of the next human force.
2. Prediction-based bound, per axis: [α â_h − λσ̃, α â_h + λσ̃], σ̃ = max(σ, sigma_min_N),
   intersected with ±max_force_N; candidates: a ``levels``³ grid over the box (the centre
   α â_h first, so that it wins ties).
3. Reward of the previous transition, r = r_task(s_t) − β r_human(a_h,t) in ``reward-shaping``
   mode, r = r_task(s_t) otherwise; centred, r̃ = r − r̄ with the running mean r̄ (rate
   max(1/n, 0.01)) — reward centring (Naik, Wan, Tomar & Sutton 2024, "Reward centering"), so
   that an untried action is neither optimistic nor pessimistic.
4. Q-learning target y = Q(z_{t−1}) + η (r̃ + γ max_a' Q⁺(s_t, a') − Q(z_{t−1})), the max over
   the candidates at s_t (Q⁺ = Q' in ``q-augmentation`` mode, Q otherwise), and one sparse-GP
   update at z_{t−1} (the input of the action taken).
5. Selection (ε-greedy): with probability ε a uniform candidate, else the best by the mode.

Human signal and the four combinations of Knox & Stone (AAMAS 2010, "Combining manual feedback
with subsequent MDP reward signals for reinforcement learning"; AAMAS 2012, "Reinforcement
learning from simultaneous human and MDP reward"). The predicted human signal is
Ĥ(s, a) = −‖a − α â_h‖² (N²): the predicted human effort the robot's force leaves undone (0 when
the robot supplies the share α of the human's predicted force); its weight is β, so βĤ is in
the units of β r_human.
* ``reward-shaping`` (default): R' = r_task − β r_human — the human signal is the realised effort
  (H = −r_human, what Ĥ predicts); argmax_a Q for action and target.
* ``q-augmentation``: Q'(s, a) = Q(s, a) + β Ĥ(s, a) chooses the action and gives the bootstrap
  value max_a' Q'(s', a') of the target (the human signal is learnt into Q).
* ``action-biasing``: Q' chooses the action only; targets use max_a' Q.
* ``control-sharing``: with probability ``share_probability`` the action is argmax_a Ĥ (the
  bound's centre α â_h), otherwise argmax_a Q.
Knox & Stone anneal the human weight over episodes: in a campaign of episodes
(`LearnerContext.episode`) the learners multiply β by ``human_weight_decay``^episode and keep
the Q function (`GPQAgent.start_episode`); a lone session is one episode with the weights constant.

Defaults: β = 0.005 N⁻² (0.005·(20 N)² = 2 per step, the task reward 2 m from the goal), γ = 0.9 (a
horizon of ~1 s at dt = 0.1 s), η = learning_rate = 0.5, α = 1.0 (range [−1, 10]; α < 0 makes the
robot resist the human), λ = 2.0, sigma_min_N = 0.5 N, levels = 3 (27 candidates), ε = epsilon =
0.1, share_probability = 0.5, max_force_N = 30 N (the task's `max_robot_force_N`), GP budget 100,
novelty_tol 0.05, σ_f = 5, σ_n = 1. All random draws (two uniforms per step, always) come from the
generator given to `reset`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError
from phri_data.learners.rl.human_action import HumanActionPredictor
from phri_data.learners.rl.sparse_gp import SparseOnlineGP

Array = NDArray[np.float64]
COMBINE_MODES = ("reward-shaping", "q-augmentation", "action-biasing", "control-sharing")
LENGTH_SCALES = np.array([0.25] * 3 + [0.25] * 3 + [10.0] * 3 + [5.0] * 3)
"""GP length scales of z = [p (m), v (m/s), â_h (N), a (N)]."""
MIN_REWARD_RATE = 0.01
MAX_BETA = 1.0
"""Largest human weight β (N⁻²), 200 times the default: β (40 N)² = 1600 per step already
outweighs the task reward (~2) a thousandfold, and β r_human stays finite."""
MIN_GP_STD, MAX_GP_STD = 1e-3, 1e3
"""Range of the GP's signal_std and noise_std (units of Q, a return of O(10)): squared, they
stay far from float64 underflow and overflow in the kernel matrix."""
MIN_NOVELTY_TOL = 1e-6
"""Smallest ALD threshold of a learner's GP (fraction of σ_f²): below it near-duplicate states
join the dictionary over a long run and K_DD turns singular in float64 (NaN targets)."""


@dataclass(frozen=True)
class GPQSettings:
    """Every setting of the GP-Q core (see the module docstring for meanings and units)."""

    combine: str = "reward-shaping"
    beta: float = 0.005
    gamma: float = 0.9
    learning_rate: float = 0.5
    alpha: float = 1.0
    lam: float = 2.0
    sigma_min_N: float = 0.5
    levels: int = 3
    epsilon: float = 0.1
    share_probability: float = 0.5
    max_force_N: float = 30.0
    budget: int = 100
    novelty_tol: float = 0.05
    signal_std: float = 5.0
    noise_std: float = 1.0
    dt_s: float = 0.1
    learner: str = "gp-q"

    def __post_init__(self) -> None:
        name = self.learner
        if self.combine not in COMBINE_MODES:
            raise LearnerError(
                f"{name}: combine must be one of {', '.join(COMBINE_MODES)}, got {self.combine!r}"
            )
        _in(name, "beta", self.beta, 0.0, MAX_BETA, low_open=False)
        _in(name, "gamma", self.gamma, 0.0, 1.0, low_open=False, high_open=True)
        _in(name, "learning_rate", self.learning_rate, 0.0, 1.0)
        _in(name, "alpha", self.alpha, -1.0, 10.0, low_open=False)
        _in(name, "lam", self.lam, 0.0, 100.0, low_open=False)
        _in(name, "sigma_min_N", self.sigma_min_N, 0.0, 100.0)
        _in(name, "epsilon", self.epsilon, 0.0, 1.0, low_open=False)
        _in(name, "share_probability", self.share_probability, 0.0, 1.0, low_open=False)
        _in(name, "max_force_N", self.max_force_N, 0.0, 1e4)
        _in(name, "dt_s", self.dt_s, 0.0, 10.0)
        _in(name, "signal_std", self.signal_std, MIN_GP_STD, MAX_GP_STD, low_open=False)
        _in(name, "noise_std", self.noise_std, MIN_GP_STD, MAX_GP_STD, low_open=False)
        _in(name, "novelty_tol", self.novelty_tol, MIN_NOVELTY_TOL, 1.0, low_open=False)
        if (
            isinstance(self.levels, bool)
            or not isinstance(self.levels, int)
            or not (1 <= self.levels <= 9 and self.levels % 2 == 1)
        ):
            raise LearnerError(
                f"{name}: levels must be an odd integer in [1, 9], got {self.levels!r}"
            )


def _in(
    learner: str,
    name: str,
    value: float,
    low: float,
    high: float,
    *,
    low_open: bool = True,
    high_open: bool = False,
) -> None:
    ok = math.isfinite(value) and (value > low if low_open else value >= low)
    ok = ok and (value < high if high_open else value <= high)
    if not ok:
        lo_b, hi_b = "(" if low_open else "[", ")" if high_open else "]"
        raise LearnerError(f"{learner}: {name} must be in {lo_b}{low}, {high}{hi_b}, got {value!r}")


def _grid_offsets(levels: int) -> Array:
    """Unit offsets (levels³, 3) in [−1, 1]³, the all-zero centre first."""
    axis = np.linspace(-1.0, 1.0, levels)
    grid = np.array(list(itertools.product(axis, axis, axis)))
    order = np.argsort(np.abs(grid).sum(axis=1), kind="stable")
    out: Array = grid[order]
    return out


class GPQAgent:
    """The GP-Q decision core (see the module docstring)."""

    def __init__(self, settings: GPQSettings) -> None:
        self.settings = settings
        self.offsets = _grid_offsets(settings.levels)
        self.predictor = HumanActionPredictor(dt_s=settings.dt_s)
        self.gp = self._new_gp()
        self._rng: np.random.Generator | None = None
        self._clear()

    def _new_gp(self) -> SparseOnlineGP:
        s = self.settings
        return SparseOnlineGP(
            LENGTH_SCALES,
            signal_std=s.signal_std,
            noise_std=s.noise_std,
            budget=s.budget,
            novelty_tol=s.novelty_tol,
        )

    def _clear(self) -> None:
        self.n_steps_ = 0
        self.reward_mean_ = 0.0
        self.last_reward_ = 0.0
        self.last_action_ = np.zeros(3)
        self.last_bound_ = (np.zeros(3), np.zeros(3))
        self.last_prediction_ = (np.zeros(3), np.zeros(3))
        self.last_choice_ = "none"
        self._z_prev: Array | None = None
        self._q_prev = 0.0

    def reset(self, rng: np.random.Generator) -> None:
        """Forget everything (new GP, filter at rest); draws come from rng from now on."""
        self._rng = rng
        self.gp = self._new_gp()
        self.predictor.reset()
        self._clear()

    def start_episode(self, rng: np.random.Generator) -> None:
        """Start a new episode keeping what was learnt (GP, running reward mean, step count):
        the filter restarts at rest and the next step has no previous transition to learn
        from; draws come from rng from now on. (A caller may replace ``settings`` before, e.g.
        with an annealed β.)"""
        self._rng = rng
        self.predictor.reset()
        self._z_prev = None
        self._q_prev = 0.0

    def _bound(self, state: Array, a_hat: Array, sigma: Array) -> tuple[Array, Array, Array]:
        """The candidates' centre and box [lo, hi] (each (3,) N) at state [p, v] (6,) given the
        predicted human force â_h and its std σ (3,) N: the prediction-based bound, centre
        α â_h, half-width λ max(σ, sigma_min_N), within ±max_force_N. A subclass may move it
        (`phri_data.learners.rl.mpc_gp_q`)."""
        s = self.settings
        centre = s.alpha * a_hat
        width = s.lam * np.maximum(sigma, s.sigma_min_N)
        lo = np.clip(centre - width, -s.max_force_N, s.max_force_N)
        hi = np.clip(centre + width, -s.max_force_N, s.max_force_N)
        return centre, lo, hi

    def _reward(self, state: Array, a_h: Array, r_task: float) -> float:
        """Reward of the transition into state [p, v] (6,) with measured human force a_h (3,) N:
        r_task − β ‖a_h‖² in ``reward-shaping`` mode, r_task otherwise (a subclass may shape it
        otherwise)."""
        s = self.settings
        return r_task - (s.beta * float(a_h @ a_h) if s.combine == "reward-shaping" else 0.0)

    def step(self, state: Array, a_h_N: Array, r_task: float) -> Array:
        """Learn from the last transition and choose the robot force (3,) N at state [p, v] (6,)
        with measured human force a_h_N (3,) and task reward r_task of reaching this state."""
        if self._rng is None:
            raise LearnerError("gp-q used before reset()")
        s = self.settings
        state = np.asarray(state, dtype=np.float64)
        a_h = np.asarray(a_h_N, dtype=np.float64)
        if state.shape != (6,) or not np.all(np.isfinite(state)):
            raise LearnerError(f"gp-q: state must be finite (6,), got {state!r}")
        if not math.isfinite(r_task):
            raise LearnerError(f"gp-q: r_task must be finite, got {r_task!r}")
        self.predictor.update(a_h)
        a_hat, sigma = self.predictor.predict()
        centre, lo, hi = self._bound(state, a_hat, sigma)
        mid = np.clip(centre, lo, hi)
        cands = mid + self.offsets * np.where(self.offsets < 0, mid - lo, hi - mid)
        z = np.hstack([np.tile(np.concatenate([state, a_hat]), (len(cands), 1)), cands])
        h_hat = -np.sum((cands - centre) ** 2, axis=1)
        if self._z_prev is not None:
            reward = self._reward(state, a_h, r_task)
            self.reward_mean_ += max(1.0 / (self.n_steps_ + 1), MIN_REWARD_RATE) * (
                reward - self.reward_mean_
            )
            self.last_reward_ = reward
            k_z, version = self.gp.kernel_vectors(z), self.gp.version_
            q_next = self.gp.mean_from_kernel(k_z)
            if s.combine == "q-augmentation":
                q_next = q_next + s.beta * h_hat
            target = reward - self.reward_mean_ + s.gamma * float(np.max(q_next))
            y = self._q_prev + s.learning_rate * (target - self._q_prev)
            self.gp.update(self._z_prev, y)
            # the kernel vectors stay valid unless the update changed the dictionary
            q = self.gp.mean_from_kernel(
                k_z if self.gp.version_ == version else self.gp.kernel_vectors(z)
            )
        else:
            q = self.gp.predict_mean(z)
        u_explore, u_share = self._rng.random(2)
        if u_explore < s.epsilon:
            idx, self.last_choice_ = int(self._rng.integers(len(cands))), "explore"
        elif s.combine == "control-sharing" and u_share < s.share_probability:
            idx, self.last_choice_ = int(np.argmax(h_hat)), "human"
        elif s.combine in ("q-augmentation", "action-biasing"):
            idx, self.last_choice_ = int(np.argmax(q + s.beta * h_hat)), "greedy"
        else:
            idx, self.last_choice_ = int(np.argmax(q)), "greedy"
        self._z_prev, self._q_prev = z[idx], float(q[idx])
        self.n_steps_ += 1
        self.last_action_ = cands[idx].copy()
        self.last_bound_ = (lo, hi)
        self.last_prediction_ = (a_hat, sigma)
        return self.last_action_.copy()

    def state_dict(self) -> dict[str, Any]:
        """Settings and learned-state summary (JSON-able)."""
        lo, hi = self.last_bound_
        a_hat, sigma = self.last_prediction_
        return {
            "settings": {k: getattr(self.settings, k) for k in self.settings.__dataclass_fields__},
            "gp": self.gp.state_dict(),
            "n_steps": self.n_steps_,
            "reward_mean": self.reward_mean_,
            "last_reward": self.last_reward_,
            "last_action_N": [float(v) for v in self.last_action_],
            "last_bound_N": [[float(v) for v in lo], [float(v) for v in hi]],
            "predicted_human_N": [float(v) for v in a_hat],
            "predicted_human_std_N": [float(v) for v in sigma],
            "last_choice": self.last_choice_,
        }
