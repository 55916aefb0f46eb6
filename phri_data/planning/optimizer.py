"""Trajectory optimisation: ξ* = argmin_ξ θᵀΦ(ξ) over the interior joint waypoints.

The start and goal waypoints are fixed; the W−2 interior waypoints (URDF joint angles, rad) are
the variables, bounded by the joint limits of `ArmKinematics.lower_rad/upper_rad`. The solver is
scipy's L-BFGS-B with the task's analytic gradient (``gradient="analytic"``) or scipy's 2-point
finite differences of the same objective (``gradient="finite-difference"``, for benchmarks);
the analytic runs go through `phri_data.planning.lbfgsb.run_lbfgsb`, scipy's L-BFGS-B routine
without `scipy.optimize.minimize`'s per-call overhead (the same numbers, bit for bit).
The initial guess is the straight line in joint space, or a given warm start. Everything is
deterministic: the same inputs give bit-identical plans.

Procedure (defaults in `TrajectoryOptimizer`):
1. Minimise θᵀΦ with the non-smooth study features (|·| of the cup feature, the keep-out hinge)
   replaced by C¹ Huber forms of width ``smoothing`` = 0.05 (see `phri_data.tasks.features`):
   L-BFGS-B stalls at the kinks of the exact features (line-search failures, poor local minima:
   on `laptop` the exact-only solve ends ~2x above the smoothed one). This stage runs in
   whitened coordinates y = U (x − x_start), UᵀU = the interior second-difference matrix (half
   the efficiency Hessian), which removes the O(W²) conditioning of the efficiency term (about
   half the iterations on cup/laptop). Box bounds do not survive that change of variables, so
   the stage is unbounded and is rerun in joint coordinates with the bounds whenever its end
   point leaves the joint limits (``precondition=False`` always runs it that way).
2. Polish in joint coordinates, with the bounds and the exact features, for at most
   ``polish_iterations`` = 20 iterations.
3. Return the candidate (initial guess, stage ends) with the lowest exact objective; every
   candidate is within the joint limits.

Table: the study planner constrained the EE above the table (z ≥ 0, the table top, see
`phri_data.tasks.base.TABLE_HEIGHT_WORLD_M`). Box bounds cannot express that, so a penalty
ρ Σ_i max(0, h_min − z_i)², ρ = 100 per m², on the interior waypoints' EE (link 7 origin)
heights is added to the objective: from the start when a ``table`` feature has positive
weight (it pulls the EE down), otherwise once a stage's plan dips more than 1 mm below
``min_ee_height_m`` — the next stage repairs a dip of less than 2 cm, a deeper one restarts
stage 1 from the initial guess. The penalised optimum may still dip by about θ_table / 2ρ
(5 mm at θ_table = 1).
Set ``min_ee_height_m=None`` to optimise θᵀΦ alone.

L-BFGS-B stops at a relative cost decrease below ``ftol`` = 1e-5 or after ``max_iterations``
(smoothed stage) / ``polish_iterations`` (exact stage) iterations, at most twice as many
evaluations. Typical cold plans (31 waypoints, straight-line start, θ*) take 100-220 objective
evaluations of ~0.5 ms (`benchmarks/replan.py`); warm starts from a nearby plan 40-100.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import cholesky, solve_triangular
from scipy.optimize import Bounds, minimize

from phri_data.errors import PlanningError, TaskError
from phri_data.planning.lbfgsb import run_lbfgsb
from phri_data.robot.description import N_JOINTS
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks.base import TABLE_HEIGHT_WORLD_M, Task

Array = NDArray[np.float64]
GradientMode = Literal["analytic", "finite-difference"]
_HEIGHT_TOLERANCE_M = 1e-3
_REPAIR_DEPTH_M = 0.02


class FeatureModel(Protocol):
    """Φ(ξ) (F,) and ∂Φ/∂ξ (F, W, 7) of waypoints ξ (W, 7) rad; a `Task` is one."""

    def features(self, xi: Array, kinematics: ArmKinematics, *, smoothing: float = 0.0) -> Array:
        """Φ(ξ) (F,)."""
        ...

    def features_and_gradients(
        self, xi: Array, kinematics: ArmKinematics, *, smoothing: float = 0.0
    ) -> tuple[Array, Array]:
        """Φ(ξ) (F,) and ∂Φ/∂ξ (F, W, 7)."""
        ...


@dataclass(frozen=True)
class PlanResult:
    """One optimisation: waypoints (W, 7) rad and diagnostics.

    cost / initial_cost: exact θᵀΦ (+ the height penalty when `height_penalty_active`) of the
    plan and of the initial guess; n_evaluations: objective calls (finite-difference calls
    included); message: L-BFGS-B's last status.
    """

    waypoints_rad: Array
    cost: float
    initial_cost: float
    n_evaluations: int
    n_iterations: int
    height_penalty_active: bool
    message: str


@dataclass(frozen=True, eq=False)
class TrajectoryOptimizer:
    """Plans joint trajectories for one task; settings only, no state between calls.

    Settings: ``gradient`` "analytic" | "finite-difference"; ``smoothing`` Huber width of the
    first stage (0 = exact features only, no polish); ``max_iterations`` of that stage;
    ``polish_iterations`` of the exact stage; ``precondition`` runs the first stage in
    whitened coordinates; ``ftol`` L-BFGS-B relative-decrease tolerance;
    ``min_ee_height_m`` EE height floor (m, world z; None = off) and its penalty weight
    ``height_penalty_per_m2`` (cost per m²); ``cost_features`` the Φ the cost θᵀΦ is built
    from (None: the task's own features; a study planner's cost terms, see
    `phri_data.planning.study_planner`); ``trust_box_rad`` keeps every interior joint angle
    within that distance (rad) of the initial guess (None: only the joint limits). Not
    thread-safe: it uses the caller's
    `ArmKinematics`, which owns a pinocchio Data.
    """

    task: Task
    kinematics: ArmKinematics
    gradient: GradientMode = "analytic"
    smoothing: float = 0.05
    max_iterations: int = 300
    polish_iterations: int = 20
    precondition: bool = True
    ftol: float = 1e-5
    min_ee_height_m: float | None = TABLE_HEIGHT_WORLD_M
    height_penalty_per_m2: float = 100.0
    cost_features: FeatureModel | None = None
    trust_box_rad: float | None = None

    def __post_init__(self) -> None:
        if self.gradient not in ("analytic", "finite-difference"):
            raise PlanningError(
                f"gradient must be 'analytic' or 'finite-difference', got {self.gradient!r}"
            )
        for name in ("smoothing", "ftol", "height_penalty_per_m2"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise PlanningError(f"{name} must be a finite number >= 0, got {value}")
        if self.max_iterations < 1 or self.polish_iterations < 0:
            raise PlanningError(
                f"max_iterations must be >= 1 and polish_iterations >= 0, got "
                f"{self.max_iterations} and {self.polish_iterations}"
            )

    def plan(
        self,
        theta: Sequence[float] | Array,
        start_q: Sequence[float] | Array,
        goal_q: Sequence[float] | Array,
        n_waypoints: int = 31,
        init: Array | None = None,
    ) -> Array:
        """Optimal waypoints (n_waypoints, 7) rad from start_q to goal_q (7,) for weights θ."""
        return self.optimize(theta, start_q, goal_q, n_waypoints, init).waypoints_rad

    def optimize(
        self,
        theta: Sequence[float] | Array,
        start_q: Sequence[float] | Array,
        goal_q: Sequence[float] | Array,
        n_waypoints: int = 31,
        init: Array | None = None,
    ) -> PlanResult:
        """`plan` with diagnostics. init (n_waypoints, 7): warm start; its first and last
        waypoints are replaced by start_q / goal_q and the rest clipped to the joint limits."""
        th = self._theta(theta)
        xi0 = self._initial_guess(start_q, goal_q, n_waypoints, init)
        run = _Run(self, th, xi0)
        x0 = xi0[1:-1].ravel()
        if n_waypoints <= 2:
            cost = run.exact_cost(x0, penalty=False)
            return PlanResult(xi0, cost, cost, 1, 0, False, "no interior waypoints")
        # A positive table weight pulls the EE down: enforce the floor from the start.
        penalty = self.min_ee_height_m is not None and any(
            name == "table" and w > 0 for name, w in zip(self.task.feature_names, th, strict=True)
        )
        polish = self.smoothing > 0 and self.polish_iterations > 0
        pre = self.precondition
        x = run.stage(x0, self.smoothing, self.max_iterations, penalty, whiten=pre)
        depth = self._height_violation(run.waypoints(x))
        if not penalty and depth > _HEIGHT_TOLERANCE_M:
            penalty = True
            if depth > _REPAIR_DEPTH_M:  # deep: restart from the initial guess
                x = run.stage(x0, self.smoothing, self.max_iterations, penalty, whiten=pre)
            elif not polish:  # shallow: repair now, or in the polish stage below
                x = run.stage(x, self.smoothing, self.max_iterations, penalty)
        if polish:
            x = run.stage(x, 0.0, self.polish_iterations, penalty)
            if not penalty and self._height_violation(run.waypoints(x)) > _HEIGHT_TOLERANCE_M:
                penalty = True
                x = run.stage(x, 0.0, self.polish_iterations, penalty)
        # Best exact objective among the initial guess and every stage's end point.
        candidates = run.candidates(x0)
        costs = [run.exact_cost(c, penalty) for c in candidates]
        best = int(np.argmin(costs))  # first of equal costs: deterministic
        return PlanResult(
            waypoints_rad=run.waypoints(candidates[best]),
            cost=costs[best],
            initial_cost=costs[0],
            n_evaluations=run.n_evaluations,
            n_iterations=run.n_iterations,
            height_penalty_active=penalty,
            message=run.message,
        )

    # ---- internals -------------------------------------------------------------------------

    def _height_violation(self, xi: Array) -> float:
        """How far (m) the lowest interior EE position is below min_ee_height_m (≤ 0: none)."""
        if self.min_ee_height_m is None or len(xi) <= 2:
            return 0.0
        z = self.kinematics.ee_poses_batched(xi[1:-1])[0][:, 2]
        return self.min_ee_height_m - float(np.min(z))

    def _objective(
        self, theta: Array, xi: Array, smoothing: float, penalty: bool
    ) -> Callable[[Array], tuple[float, Array]]:
        """f(x) -> (θᵀΦ(ξ) [+ height penalty], ∂/∂x) over the flattened interior x ((W−2)·7,).

        `xi` (W, 7) is a private buffer whose interior is overwritten on each call. With
        ``gradient="finite-difference"`` only the value is computed (the gradient is empty).
        """
        task, kin = self.task, self.kinematics
        model: FeatureModel = self.cost_features or task
        n_int = len(xi) - 2
        analytic = self.gradient == "analytic"
        h_min = self.min_ee_height_m if self.min_ee_height_m is not None else 0.0
        rho = self.height_penalty_per_m2

        def fun(x: Array) -> tuple[float, Array]:
            xi[1:-1] = x.reshape(n_int, N_JOINTS)
            grad: Array
            try:
                if analytic:
                    values, grads = model.features_and_gradients(xi, kin, smoothing=smoothing)
                    full = (theta @ grads.reshape(len(theta), -1)).reshape(-1, N_JOINTS)
                    grad = full[1:-1].ravel()
                else:
                    values = model.features(xi, kin, smoothing=smoothing)
                    grad = np.zeros(0)
            except TaskError as err:
                raise PlanningError(f"cannot evaluate task {task.name!r}: {err}") from err
            cost = float(theta @ values)
            if penalty:
                if analytic:
                    pos, _, jac = kin.ee_poses_and_jacobians(xi[1:-1])
                else:
                    pos = kin.ee_poses_batched(xi[1:-1])[0]
                below = np.maximum(0.0, h_min - pos[:, 2])
                cost += rho * float(below @ below)
                if analytic:
                    grad = grad - (2.0 * rho * below[:, None] * jac[:, 2, :]).ravel()
            return cost, grad

        return fun

    def _theta(self, theta: Sequence[float] | Array) -> Array:
        th = np.asarray(theta, dtype=np.float64)
        n = len(self.task.feature_names)
        if th.shape != (n,) or not np.all(np.isfinite(th)):
            raise PlanningError(
                f"theta for task {self.task.name!r} must be {n} finite weights "
                f"{self.task.feature_names}, got {th.tolist()}"
            )
        return th

    def _initial_guess(
        self,
        start_q: Sequence[float] | Array,
        goal_q: Sequence[float] | Array,
        n_waypoints: int,
        init: Array | None,
    ) -> Array:
        lo, hi = self.kinematics.lower_rad, self.kinematics.upper_rad
        ends = []
        for name, q in (("start_q", start_q), ("goal_q", goal_q)):
            arr = np.asarray(q, dtype=np.float64)
            if arr.shape != (N_JOINTS,) or not np.all(np.isfinite(arr)):
                raise PlanningError(f"{name} must be 7 finite joint angles (rad), got {arr}")
            if np.any(arr < lo - 1e-9) or np.any(arr > hi + 1e-9):
                raise PlanningError(f"{name} {arr.tolist()} is outside the joint limits")
            ends.append(arr)
        if isinstance(n_waypoints, bool) or not isinstance(n_waypoints, int | np.integer):
            raise PlanningError(f"n_waypoints must be an integer >= 2, got {n_waypoints!r}")
        if n_waypoints < 2:
            raise PlanningError(f"n_waypoints must be >= 2, got {n_waypoints}")
        if init is None:
            frac = np.linspace(0.0, 1.0, n_waypoints)[:, None]
            xi = ends[0] + frac * (ends[1] - ends[0])
        else:
            xi = np.array(init, dtype=np.float64)
            if xi.shape != (n_waypoints, N_JOINTS) or not np.all(np.isfinite(xi)):
                raise PlanningError(
                    f"init must be finite waypoints of shape ({n_waypoints}, 7), got {xi.shape}"
                )
            xi = np.clip(xi, lo, hi)
        xi[0], xi[-1] = ends
        return np.asarray(xi, dtype=np.float64)


class _Run:
    """State of one `optimize` call: the stages' end points and evaluation counts."""

    def __init__(self, opt: TrajectoryOptimizer, theta: Array, xi0: Array) -> None:
        self.opt, self.theta, self.xi0 = opt, theta, xi0
        n_int = max(len(xi0) - 2, 0)
        lo, hi = np.tile(opt.kinematics.lower_rad, n_int), np.tile(opt.kinematics.upper_rad, n_int)
        if opt.trust_box_rad is not None:  # the initial guess lies inside the limits
            x0 = xi0[1:-1].ravel()
            lo, hi = np.maximum(lo, x0 - opt.trust_box_rad), np.minimum(hi, x0 + opt.trust_box_rad)
        self.bounds = Bounds(lo, hi)
        self.ends: list[Array] = []
        self.n_evaluations = 0
        self.n_iterations = 0
        self.message = "initial guess"
        self._u_inv_cache: Array | None = None
        self._exact: dict[tuple[bool, bytes], float] = {}

    def waypoints(self, x: Array) -> Array:
        """Full waypoints (W, 7) for the flattened interior x."""
        xi = self.xi0.copy()
        xi[1:-1] = x.reshape(len(xi) - 2, N_JOINTS)
        return xi

    def candidates(self, x0: Array) -> list[Array]:
        """The initial interior x0 and every stage's end point, in order."""
        return [x0, *self.ends]

    def exact_cost(self, x: Array, penalty: bool) -> float:
        """θᵀΦ with the exact features (+ the height penalty when active) at x: the value an
        exact stage already computed at these very x bytes, else one evaluation (the same
        function, so the same number bit for bit)."""
        known = self._exact.get((penalty, x.tobytes()))
        if known is not None:
            return known
        self.n_evaluations += 1
        return self.opt._objective(self.theta, self.xi0.copy(), 0.0, penalty)(x)[0]

    def _recording(
        self, fun: Callable[[Array], tuple[float, Array]], smoothing: float, penalty: bool
    ) -> Callable[[Array], tuple[float, Array]]:
        """`fun`, remembering its exact values (smoothing 0) by (penalty, x bytes)."""
        if smoothing != 0.0:
            return fun

        def recorded(x: Array) -> tuple[float, Array]:
            cost, grad = fun(x)
            self._exact[(penalty, np.asarray(x, dtype=np.float64).tobytes())] = cost
            return cost, grad

        return recorded

    def stage(
        self, x: Array, smoothing: float, max_iter: int, penalty: bool, whiten: bool = False
    ) -> Array:
        """One L-BFGS-B run from x; returns its end point (within the bounds).

        ``whiten``: run in y = U (x − x_start) with UᵀU the interior second-difference matrix
        (the efficiency Hessian / 2), unbounded; if the end point leaves the joint limits the
        stage is rerun in joint coordinates with the bounds.
        """
        fun = self._recording(
            self.opt._objective(self.theta, self.xi0.copy(), smoothing, penalty), smoothing, penalty
        )
        if whiten:
            u_inv = self._u_inv()
            shape = (len(u_inv), N_JOINTS)

            def whitened(y: Array) -> tuple[float, Array]:
                cost, grad = fun(x + (u_inv @ y.reshape(shape)).ravel())
                if grad.size:
                    grad = (u_inv.T @ grad.reshape(shape)).ravel()
                return cost, grad

            y = self._minimize(whitened, np.zeros_like(x), max_iter, None)
            end = x + (u_inv @ y.reshape(shape)).ravel()
            if np.all(end >= self.bounds.lb) and np.all(end <= self.bounds.ub):
                self.ends.append(end)
                return end
        end = np.clip(self._minimize(fun, x, max_iter, self.bounds), self.bounds.lb, self.bounds.ub)
        self.ends.append(end)
        return end

    def _minimize(
        self,
        fun: Callable[[Array], tuple[float, Array]],
        x: Array,
        max_iter: int,
        bounds: Bounds | None,
    ) -> Array:
        # maxfun bounds line-search churn at the kinks of the exact features; scipy counts
        # the n + 1 calls of each finite-difference gradient as evaluations too.
        per_gradient = 1 if self.opt.gradient == "analytic" else x.size + 1
        maxfun = 2 * max_iter * per_gradient
        if self.opt.gradient == "analytic":  # `minimize`'s numbers without its overhead
            run = run_lbfgsb(fun, x, bounds, maxiter=max_iter, maxfun=maxfun, ftol=self.opt.ftol)
            self.n_evaluations += run.nfev
            self.n_iterations += run.nit
            self.message = run.message
            return run.x

        def value(y: Array) -> float:
            return fun(y)[0]

        options = {"maxiter": max_iter, "maxfun": maxfun, "ftol": self.opt.ftol}
        res = minimize(value, x, jac="2-point", method="L-BFGS-B", bounds=bounds, options=options)
        self.n_evaluations += int(res.nfev)
        self.n_iterations += int(res.nit)
        self.message = str(res.message)
        return np.asarray(res.x, dtype=np.float64)

    def _u_inv(self) -> Array:
        """U⁻¹ (n, n) for the n interior waypoints, K = tridiag(−1, 2, −1) = UᵀU."""
        if self._u_inv_cache is None:
            n = len(self.xi0) - 2
            k = 2.0 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
            u = cholesky(k, lower=False)
            self._u_inv_cache = np.asarray(solve_triangular(u, np.eye(n)), dtype=np.float64)
        return self._u_inv_cache
