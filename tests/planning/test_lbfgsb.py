"""`run_lbfgsb` is `scipy.optimize.minimize(method="L-BFGS-B")` bit for bit, on the planner's
own objectives: bounded and unbounded, stopped by convergence, by ``maxiter`` and by
``maxfun`` (the exact polish stage's line-search churn)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import Bounds

from phri_data.planning import lbfgsb
from phri_data.planning.lbfgsb import run_lbfgsb
from phri_data.planning.optimizer import TrajectoryOptimizer
from phri_data.planning.study_planner import StudyPlanner
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS

KIN = ArmKinematics()


def _problems(name: str) -> list[tuple[object, np.ndarray, Bounds | None]]:
    """(objective, x0, bounds) of the dense and the study planner on task `name`."""
    task = TASKS.get(name)
    theta = np.asarray(task.theta_star, dtype=np.float64)
    start, goal = np.asarray(task.start_q_rad), np.asarray(task.goal_q_rad)
    out = []
    for opt, n in ((TrajectoryOptimizer(task, KIN), 31), (StudyPlanner(task, KIN)._warm, 4)):
        xi = start + np.linspace(0.0, 1.0, n)[:, None] * (goal - start)
        xi[1:-1] += 0.05 * np.sin(np.arange((n - 2) * 7)).reshape(n - 2, 7)
        x0 = xi[1:-1].ravel()
        lo, hi = np.tile(KIN.lower_rad, n - 2), np.tile(KIN.upper_rad, n - 2)
        box = Bounds(np.maximum(lo, x0 - 0.02), np.minimum(hi, x0 + 0.02))
        for smoothing in (0.05, 0.0):
            fun = opt._objective(theta, xi.copy(), smoothing, name == "table")
            out += [(fun, x0, Bounds(lo, hi)), (fun, x0, box), (fun, x0, None)]
    return out


def test_the_direct_loop_runs_on_the_locked_scipy() -> None:
    """Otherwise the comparisons below would compare `minimize` with itself."""
    import scipy

    assert scipy.__version__.startswith(lbfgsb.CHECKED_SCIPY)
    assert lbfgsb._lbfgsb is not None


@pytest.mark.parametrize("name", ["cup", "table", "laptop"])
def test_run_lbfgsb_is_minimize_bit_for_bit(name: str) -> None:
    stops = set()
    for fun, x0, bounds in _problems(name):
        for maxiter, maxfun in ((300, 600), (20, 40), (3, 6)):
            args = {"maxiter": maxiter, "maxfun": maxfun, "ftol": 1e-5}
            mine = run_lbfgsb(fun, x0, bounds, **args)  # type: ignore[arg-type]
            ref = run_lbfgsb(fun, x0, bounds, **args, direct=False)  # type: ignore[arg-type]
            np.testing.assert_array_equal(mine.x, ref.x)
            assert (mine.nfev, mine.nit, mine.message) == (ref.nfev, ref.nit, ref.message)
            stops.add(mine.message)
    # converged, and stopped by each limit: every way of ending was compared
    assert any(m.startswith("CONVERGENCE") for m in stops)
    assert {"STOP: TOTAL NO. OF ITERATIONS REACHED LIMIT"} <= stops


def test_a_fixed_variable_falls_back_to_minimize() -> None:
    def fun(x: np.ndarray) -> tuple[float, np.ndarray]:
        return float(x @ x), 2.0 * x

    x0 = np.array([1.0, 0.5, -0.25])
    bounds = Bounds(np.array([-1.0, 0.5, -1.0]), np.array([1.0, 0.5, 1.0]))
    mine = run_lbfgsb(fun, x0, bounds, maxiter=50, maxfun=100, ftol=1e-12)
    ref = run_lbfgsb(fun, x0, bounds, maxiter=50, maxfun=100, ftol=1e-12, direct=False)
    np.testing.assert_array_equal(mine.x, ref.x)
    np.testing.assert_allclose(mine.x, [0.0, 0.5, 0.0], atol=1e-6)
