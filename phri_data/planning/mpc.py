"""Receding-horizon iLQR on the collaborative tasks' virtual impedance model: the guidance g(t).

Model (`ImpedanceModel`). The end effector's virtual impedance M ẍ + D ẋ = a_r + a_h
(`phri_data.tasks.collaborative`, world frame, M = 2 kg, D = 20 N·s/m) with both forces held over
the RL step dt = 0.1 s (zero-order hold) is, exactly, for z = [p (3) m, v (3) m/s],

    z(t + dt) = f_z z + f_r a_r + f_h a_h,
    f_z = [[I, τ(1 − e) I], [0, e I]],   f_r = f_h = [[(dt − τ(1 − e))/D I], [(1 − e)/D I]],

with τ = M/D = 0.1 s and e = exp(−dt/τ): the same numbers as `impedance_step`.

Cost (cost form: minimised; `MPCWeights`). Over a horizon of N steps from the goal x_d (the task's
goal, world m):

    J = Σ_{k<N} l(z_k, a_r,k, a_h,k) + l_T(z_N),
    l   = (p − x_d)ᵀQ₁(p − x_d) + vᵀQ₂v + a_rᵀR₁a_r + a_hᵀR₂a_h,
    l_T = w_T [(p − x_d)ᵀQ₁(p − x_d) + vᵀQ₂v],

Q₁ = q_pos I (m⁻²), Q₂ = q_vel I ((s/m)²), R₁ = r_robot I, R₂ = r_human I (N⁻²), w_T =
terminal_scale. The robot's force is limited to |a_r,i| ≤ max_force_N per axis.

The human. a_h is not a decision variable of this controller but a predicted disturbance: held
over the whole horizon at the prediction â_h of the next human force (the Kalman prediction of
`HumanActionPredictor` in the learners): the person is assumed to go on pushing as now. Holding
it is the simplest prediction that needs no model of the person; it is exact for a steady push
and is refreshed every RL step. So R₂ adds the constant N â_hᵀR₂â_h to J and does not move the
optimum; it is kept so that `MPCSolution.cost` is the cost above. A consequence: the part of a
push that the controller does not want (a person pulling harder towards the goal than the cost
asks for) is cancelled by the robot, as if it were to last the whole horizon.

Solve (`ImpedanceMPC.solve`). crocoddyl (Mastalli et al., "Crocoddyl: an efficient and versatile
framework for multi-contact optimal control", ICRA 2020): one `ActionModelLQR` per node in error
coordinates [p − x_d, v] with the drift f_h â_h (terminal: w_T [Q₁, Q₂]), and `SolverBoxFDDP`,
its box-constrained DDP (control-limited DDP: Tassa, Mansard & Todorov, ICRA 2014). On this
linear-quadratic model the iterative LQR (Li & Todorov, ICINCO 2004) converges in one iteration
unless a force limit is active; regularisation is off (so the solution is the exact LQR one, which
tests/learners/rl/test_mpc.py checks against scipy's discrete Riccati solution) and the problem
runs on one thread (on this 6-state, 3-control problem threads' start-up costs more than the
work). Warm start: the previous solution shifted by one step (its last control repeated).

Output: g(t) = a_r,0* + â_h (3,) N, the total force on the impedance model that the controller
wants over the next step; the robot's share g − â_h = a_r,0* is its first optimal action.

Defaults (this toolkit's choice: the framework, after Ghadirzadeh et al., IROS 2016 — GP value
functions, the human's action predicted, the robot's bounded around a guide — gives no numbers):
q_pos = 1 m⁻² (a 1 m error costs 1 per step, the scale of the gp-q task reward), q_vel = 2 (s/m)²
and r_robot = 1e-3 N⁻² (on the 1.1 m reach with no human the model's peak speed is 0.64 m/s, the
goal within 5 cm after 5.1 s, the largest force 16 N), r_human = 1e-3 N⁻² (as r_robot),
terminal_scale = 10, horizon N = 20 steps (2 s, twenty time constants M/D), max_force_N = 30 N
(the tasks' ``max_robot_force_N``).

crocoddyl is the ``mpc`` extra (``pip install "phri-data[mpc]"``); it is imported when the first
controller is built, so the rest of the package works without it.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import PlanningError
from phri_data.tasks.collaborative import CollaborativeTask

Array = NDArray[np.float64]

MAX_HORIZON: Final = 1000
"""Longest horizon (RL steps: 100 s at dt = 0.1 s); the solve costs O(N)."""
MAX_WEIGHT: Final = 1e6
"""Largest cost weight; with the smallest (1e-9) the Riccati matrices stay well within float64."""
MIN_WEIGHT: Final = 1e-9
MAX_ITERATIONS: Final = 50
"""iLQR iterations per solve (box DDP; one suffices unless a force limit is active)."""


def _crocoddyl() -> Any:
    """The crocoddyl module, or a one-line error naming the extra that installs it."""
    try:
        return importlib.import_module("crocoddyl")
    except ImportError as err:
        raise PlanningError(
            'the MPC learners need crocoddyl: pip install "phri-data[mpc]"'
        ) from err


@dataclass(frozen=True)
class ImpedanceModel:
    """The exact discrete virtual impedance model (see the module docstring).

    f_z (6, 6), f_r (6, 3) and f_h (6, 3) (= f_r): z' = f_z z + f_r a_r + f_h a_h for
    z = [p, v] (m, m/s) and forces in N, with mass_kg, damping_Ns_per_m and dt_s.
    """

    mass_kg: float
    damping_Ns_per_m: float
    dt_s: float
    f_z: Array
    f_r: Array
    f_h: Array

    @classmethod
    def of(cls, mass_kg: float, damping_Ns_per_m: float, dt_s: float) -> ImpedanceModel:
        """The model for M, D (> 0) and the step dt (> 0, s)."""
        for name, value in (("mass_kg", mass_kg), ("damping_Ns_per_m", damping_Ns_per_m)):
            if not (math.isfinite(value) and value > 0):
                raise PlanningError(f"impedance model {name} must be > 0, got {value!r}")
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise PlanningError(f"impedance model dt_s must be > 0, got {dt_s!r}")
        tau = mass_kg / damping_Ns_per_m
        e = math.exp(-dt_s / tau)
        eye, zero = np.eye(3), np.zeros((3, 3))
        f_z = np.block([[eye, tau * (1.0 - e) * eye], [zero, e * eye]])
        f_u = np.vstack(
            [(dt_s - tau * (1.0 - e)) / damping_Ns_per_m * eye, (1.0 - e) / damping_Ns_per_m * eye]
        )
        return cls(mass_kg, damping_Ns_per_m, dt_s, f_z, f_u, f_u.copy())

    @classmethod
    def of_task(cls, task: CollaborativeTask) -> ImpedanceModel:
        """The model of a collaborative task (its M, D and RL step)."""
        return cls.of(task.mass_kg, task.damping_Ns_per_m, task.rl_dt_s)

    def step(self, z: Array, a_r_N: Array, a_h_N: Array) -> Array:
        """z' (6,) from z (6,) and the forces (3,) N held over one step."""
        out: Array = self.f_z @ z + self.f_r @ a_r_N + self.f_h @ a_h_N
        return out


@dataclass(frozen=True)
class MPCWeights:
    """Cost weights (see the module docstring for units and defaults); isotropic per axis."""

    q_pos: float = 1.0
    q_vel: float = 2.0
    r_robot: float = 1e-3
    r_human: float = 1e-3
    terminal_scale: float = 10.0

    def __post_init__(self) -> None:
        for name in ("q_pos", "q_vel", "r_robot", "terminal_scale"):
            value = getattr(self, name)
            if not (math.isfinite(value) and MIN_WEIGHT <= value <= MAX_WEIGHT):
                raise PlanningError(
                    f"MPC weight {name} must be in [{MIN_WEIGHT:g}, {MAX_WEIGHT:g}], got {value!r}"
                )
        if not (math.isfinite(self.r_human) and 0.0 <= self.r_human <= MAX_WEIGHT):
            raise PlanningError(
                f"MPC weight r_human must be in [0, {MAX_WEIGHT:g}], got {self.r_human!r}"
            )

    def state_cost(self, error_m: Array, velocity_m_s: Array) -> float:
        """(p − x_d)ᵀQ₁(p − x_d) + vᵀQ₂v of one state (both (3,))."""
        e = np.asarray(error_m, dtype=np.float64)
        v = np.asarray(velocity_m_s, dtype=np.float64)
        return float(self.q_pos * (e @ e) + self.q_vel * (v @ v))


@dataclass(frozen=True)
class MPCSolution:
    """One receding-horizon solve.

    g_N (3,): the guidance g(t) = a_r,0* + â_h; a_r_N (N, 3) the optimal robot forces over the
    horizon; z (N + 1, 6) the predicted states [p, v] (world m, m/s); cost: J including the
    constant human term; iterations: iLQR iterations of this solve; gains (N, 3, 6): the
    feedback gains K_k of the last backward pass, δa_r,k = −K_k δz_k (crocoddyl's sign), in N
    per unit of z (N/m, N·s/m).
    """

    g_N: Array
    a_r_N: Array
    z: Array
    cost: float
    iterations: int
    gains: Array


class ImpedanceMPC:
    """Receding-horizon iLQR on the virtual impedance model (see the module docstring).

    ``solve(z, â_h)`` once per RL step; `reset` forgets the warm start.
    """

    def __init__(
        self,
        model: ImpedanceModel,
        goal_m: Array,
        weights: MPCWeights | None = None,
        *,
        horizon: int = 20,
        max_force_N: float = 30.0,
    ) -> None:
        if isinstance(horizon, bool) or not isinstance(horizon, int):
            raise PlanningError(f"MPC horizon must be an integer, got {horizon!r}")
        if not 1 <= horizon <= MAX_HORIZON:
            raise PlanningError(f"MPC horizon must be in [1, {MAX_HORIZON}], got {horizon}")
        if not (math.isfinite(max_force_N) and max_force_N > 0):
            raise PlanningError(f"MPC max_force_N must be > 0, got {max_force_N!r}")
        goal = np.asarray(goal_m, dtype=np.float64)
        if goal.shape != (3,) or not np.all(np.isfinite(goal)):
            raise PlanningError(f"MPC goal must be a finite (3,) position, got {goal_m!r}")
        self.model = model
        self.goal_m = goal
        self.weights = weights if weights is not None else MPCWeights()
        self.horizon = horizon
        self.max_force_N = float(max_force_N)
        self._croc = _crocoddyl()
        w = self.weights
        # crocoddyl's LQR cost is ½ zᵀQz + ½ uᵀRu: twice the weights give l exactly
        self._q = 2.0 * np.diag([w.q_pos] * 3 + [w.q_vel] * 3)
        self._r = 2.0 * w.r_robot * np.eye(3)
        self._terminal = self._lqr(w.terminal_scale * self._q, np.zeros(6))
        self._warm: tuple[list[Array], list[Array]] | None = None

    @classmethod
    def for_task(
        cls, task: CollaborativeTask, weights: MPCWeights | None = None, *, horizon: int = 20
    ) -> ImpedanceMPC:
        """The controller of a collaborative task: its model, goal and robot force limit."""
        return cls(
            ImpedanceModel.of_task(task),
            np.asarray(task.goal_pos_world_m, dtype=np.float64),
            weights,
            horizon=horizon,
            max_force_N=float(task.max_robot_force_N),
        )

    def _lqr(self, q: Array, drift: Array) -> Any:
        m = self.model
        model = self._croc.ActionModelLQR(
            m.f_z, m.f_r, q, self._r, np.zeros((6, 3)), drift, np.zeros(6), np.zeros(3)
        )
        model.u_lb = -self.max_force_N * np.ones(3)
        model.u_ub = self.max_force_N * np.ones(3)
        return model

    def reset(self) -> None:
        """Forget the warm start (a new episode)."""
        self._warm = None

    def solve(self, state: Array, a_h_pred_N: Array) -> MPCSolution:
        """Solve from state [p, v] (6,) (world m, m/s) with the human force held at â_h (3,) N;
        warm-started from the previous solve shifted by one step."""
        z0 = np.asarray(state, dtype=np.float64)
        a_h = np.asarray(a_h_pred_N, dtype=np.float64)
        if z0.shape != (6,) or not np.all(np.isfinite(z0)):
            raise PlanningError(f"MPC state must be finite [p, v] of shape (6,), got {state!r}")
        if a_h.shape != (3,) or not np.all(np.isfinite(a_h)):
            raise PlanningError(f"MPC human force must be finite of shape (3,), got {a_h_pred_N!r}")
        e0 = z0 - np.concatenate([self.goal_m, np.zeros(3)])
        running = self._lqr(self._q, self.model.f_h @ a_h)
        problem = self._croc.ShootingProblem(e0, [running] * self.horizon, self._terminal)
        problem.nthreads = 1
        solver = self._croc.SolverBoxFDDP(problem)
        solver.reg_min = 0.0
        if self._warm is None:
            xs_init: list[Array] = []
            us_init: list[Array] = []
        else:
            xs_prev, us_prev = self._warm
            xs_init = [e0, *xs_prev[2:], xs_prev[-1]]
            us_init = [*us_prev[1:], us_prev[-1]]
        solver.solve(xs_init, us_init, MAX_ITERATIONS, False, 0.0)
        xs = [np.array(x, dtype=np.float64) for x in solver.xs]
        us = [np.array(u, dtype=np.float64) for u in solver.us]
        if not all(np.all(np.isfinite(u)) for u in us):
            raise PlanningError(f"MPC solve from state {z0.tolist()} gave a non-finite force")
        self._warm = (xs, us)
        a_r = np.array(us)
        z = np.array(xs) + np.concatenate([self.goal_m, np.zeros(3)])
        cost = float(solver.cost) + self.horizon * self.weights.r_human * float(a_h @ a_h)
        return MPCSolution(
            g_N=a_r[0] + a_h,
            a_r_N=a_r,
            z=z,
            cost=cost,
            iterations=int(solver.iter),
            gains=np.array([np.array(k, dtype=np.float64) for k in solver.K]),
        )
