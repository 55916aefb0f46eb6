"""L-BFGS-B without `scipy.optimize.minimize`'s per-call overhead, same numbers bit for bit.

A study replan is two short L-BFGS-B runs on 14 variables (4–20 objective evaluations each);
`minimize` spends ~1 ms per run on preparation (bounds standardised twice, a `ScalarFunction`
with array-namespace detection, a Python loop over the bounds) and tens of µs per evaluation
in its memoising wrappers: 10–15 % of a closed-loop `map` session. `run_lbfgsb` drives scipy's
own L-BFGS-B routine (``scipy.optimize._lbfgsb.setulb``) with the loop of
``scipy.optimize._lbfgsb_py._minimize_lbfgsb`` (scipy 1.17): the same routine on the same
inputs, the objective evaluated at the same points (the initial point first, then whenever the
routine asks at a point that differs from the last one evaluated, as `ScalarFunction` decides
with `numpy.array_equal`), the same stopping rules (``maxiter`` iterations, more than ``maxfun``
evaluations checked at each new iteration, ``ftol`` as ``factr = ftol / eps``, ``gtol`` 1e-5,
10 corrections, 20 line-search steps). `tests/planning/test_lbfgsb.py` checks it against
`minimize` bit for bit. Where scipy is not a release it was checked on (`CHECKED_SCIPY`), that
routine is not importable or takes other arguments, or a variable is fixed (lower = upper
bound, which `minimize` removes first), it falls back to `minimize` itself.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import Bounds, minimize

CHECKED_SCIPY = ("1.17.",)
"""scipy releases whose private L-BFGS-B binding and task codes the direct loop was checked
against (`tests/planning/test_lbfgsb.py`); any other release uses `minimize`."""

try:  # scipy's private binding; absent or different elsewhere: `minimize` is used
    from scipy import __version__ as _scipy_version
    from scipy.optimize import _lbfgsb
    from scipy.optimize._lbfgsb_py import status_messages, task_messages

    if not _scipy_version.startswith(CHECKED_SCIPY):
        _lbfgsb = None
except ImportError:  # pragma: no cover - depends on the installed scipy
    _lbfgsb = None

Array = NDArray[np.float64]
Objective = Callable[[Array], tuple[float, Array]]

MAXCOR = 10
"""Stored corrections (scipy's default ``maxcor``)."""
GTOL = 1e-5
"""Projected-gradient tolerance (scipy's default ``gtol``)."""
MAXLS = 20
"""Line-search steps per iteration (scipy's default ``maxls``)."""


@dataclass(frozen=True)
class LbfgsbResult:
    """x (n,) the end point; nfev objective evaluations; nit iterations; message as scipy's."""

    x: Array
    nfev: int
    nit: int
    message: str


def run_lbfgsb(
    fun: Objective,
    x0: Array,
    bounds: Bounds | None,
    *,
    maxiter: int,
    maxfun: int,
    ftol: float,
    direct: bool = True,
) -> LbfgsbResult:
    """Minimise ``fun(x) -> (f, ∂f/∂x)`` from x0 (n,) within `bounds` (None: unbounded) as
    ``minimize(fun, x0, jac=True, method="L-BFGS-B", bounds=bounds, options={"maxiter":
    maxiter, "maxfun": maxfun, "ftol": ftol})`` does, bit for bit. ``direct=False`` calls
    `minimize` itself (the reference the tests compare with)."""
    x0 = np.asarray(x0, dtype=np.float64).ravel()
    fixed = bounds is not None and bool(np.any(np.asarray(bounds.lb) == np.asarray(bounds.ub)))
    if direct and _lbfgsb is not None and not fixed:
        try:
            return _direct(fun, x0, bounds, maxiter, maxfun, ftol)
        except TypeError as err:  # another scipy's binding: use its own driver
            if "setulb" not in str(err) and "argument" not in str(err):
                raise
    options = {"maxiter": maxiter, "maxfun": maxfun, "ftol": ftol}
    res = minimize(fun, x0, jac=True, method="L-BFGS-B", bounds=bounds, options=options)
    return LbfgsbResult(
        np.asarray(res.x, dtype=np.float64), int(res.nfev), int(res.nit), str(res.message)
    )


def _direct(
    fun: Objective, x0: Array, bounds: Bounds | None, maxiter: int, maxfun: int, ftol: float
) -> LbfgsbResult:
    """The loop of scipy 1.17's ``_minimize_lbfgsb`` without its wrappers (module docstring)."""
    assert _lbfgsb is not None
    n = x0.size
    nbd = np.zeros(n, np.int32)
    low_bnd = np.zeros(n, np.float64)
    upper_bnd = np.zeros(n, np.float64)
    if bounds is not None:
        lb = np.broadcast_to(np.asarray(bounds.lb, dtype=np.float64), (n,))
        ub = np.broadcast_to(np.asarray(bounds.ub, dtype=np.float64), (n,))
        if np.any(lb > ub):  # scipy's own check and message
            raise ValueError("LBFGSB - one of the lower bounds is greater than an upper bound.")
        x0 = np.clip(x0, lb, ub)
        has_lb, has_ub = ~np.isinf(lb), ~np.isinf(ub)
        low_bnd[has_lb], upper_bnd[has_ub] = lb[has_lb], ub[has_ub]
        # scipy's bounds_map: 0 none, 1 lower only, 2 both, 3 upper only
        nbd[:] = np.where(has_lb, np.where(has_ub, 2, 1), np.where(has_ub, 3, 0))
    # `ScalarFunction` evaluates at x0 first and again only where x changed.
    last_x = x0.copy()
    f_last, g_last = _evaluate(fun, last_x)
    nfev = 1
    x = np.array(x0, dtype=np.float64)
    f: float | Array = np.array(0.0, dtype=np.float64)
    g = np.zeros((n,), dtype=np.float64)
    wa = np.zeros(2 * MAXCOR * n + 5 * n + 11 * MAXCOR * MAXCOR + 8 * MAXCOR, np.float64)
    iwa = np.zeros(3 * n, dtype=np.int32)
    task = np.zeros(2, dtype=np.int32)
    ln_task = np.zeros(2, dtype=np.int32)
    lsave = np.zeros(4, dtype=np.int32)
    isave = np.zeros(44, dtype=np.int32)
    dsave = np.zeros(29, dtype=np.float64)
    factr = ftol / np.finfo(float).eps
    nit = 0
    while True:
        g = g.astype(np.float64)
        _lbfgsb.setulb(
            MAXCOR, x, low_bnd, upper_bnd, nbd, f, g, factr, GTOL, wa, iwa, task, lsave,
            isave, dsave, MAXLS, ln_task,
        )  # fmt: skip
        if task[0] == 3:  # f and g wanted at x
            if not np.array_equal(x, last_x):
                last_x = x.copy()
                f_last, g_last = _evaluate(fun, last_x)
                nfev += 1
            f, g = f_last, g_last
        elif task[0] == 1:  # a new iteration
            nit += 1
            if nit >= maxiter:
                task[0], task[1] = 5, 504
            elif nfev > maxfun:
                task[0], task[1] = 5, 502
        else:
            break
    message = status_messages[task[0]] + ": " + task_messages[task[1]]
    return LbfgsbResult(x, nfev, nit, message)


def _evaluate(fun: Objective, x: Array) -> tuple[float, Array]:
    """f (a scalar, as `ScalarFunction` keeps it) and g (n,) at a copy of x."""
    f, g = fun(np.copy(x))
    value = f if np.isscalar(f) else np.asarray(f).item()
    return cast(float, value), np.atleast_1d(g)
