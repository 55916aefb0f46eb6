"""Options of a sequential task as joint trajectories, and the task's option-sequence model.

`OptionPlanner` turns the options of a `TabletopTask` (`phri_data.tasks.tabletop`) into joint
trajectories for the arm's servo. Every keypose — above and at each option's target, and home —
is solved once by damped least-squares IK (`phri_data.robot.ik`) at home's EE orientation: the
keypose above a target seeded from home, the one at the target from the one above, so a keypose
has one joint configuration whatever came before. An option is the task's timing (pause,
transit, descend, hold, rise) of minimum-jerk joint motions between keyposes (τ = t / T,
q = q_a + (q_b − q_a)(10τ³ − 15τ⁴ + 6τ⁵), Flash & Hogan 1985), sampled every ``dt_s`` = 0.1 s
(the session's interaction-sample period): the servo's cubic spline through those waypoints
follows the profile, and a decision at an option's end extends the plan without touching what
was executed.

`OptionModel` is the option-sequence MDP a planner searches: states, available options, and
the reward of an option r = −θᵀΔΦ, the change of the task's features it makes on the planned
trajectory (−θ_path × its grid-sampled EE path length; ``home`` adds −θ_unplaced × unplaced −
θ_untidy × untidy, and −θ_away × 0, as the plan ends at home). Summed over a sequence it is
−θᵀΦ of the sequence's planned trajectory, exactly. `best_sequence` solves it by exhaustive
search (the state graph is a DAG of at most a few hundred states for two objects).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final, Generic, Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import PlanningError
from phri_data.planning.trajectory import Trajectory
from phri_data.robot.ik import DampedLeastSquaresIK
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks.tabletop import HOME, TableState, TabletopTask

Array = NDArray[np.float64]
State = TypeVar("State")
IK_TOLERANCE_M: Final = 1e-3
"""Largest IK position error (m) of a keypose."""


class OptionModel(Protocol[State]):
    """An option-sequence MDP: ``initial()``; ``available(state)`` the options that can start
    there, in a fixed order (empty: terminal); ``step(state, option)`` -> (next state, reward)."""

    def initial(self) -> State: ...

    def available(self, state: State) -> tuple[str, ...]: ...

    def step(self, state: State, option: str) -> tuple[State, float]: ...


def _min_jerk(q_a: Array, q_b: Array, n: int) -> Array:
    """n samples (n, 7) of the minimum-jerk motion q_a → q_b at τ = 1/n, 2/n, …, 1."""
    tau = np.arange(1, n + 1, dtype=np.float64) / n
    shape = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    out: Array = q_a + shape[:, None] * (q_b - q_a)
    return out


class OptionPlanner:
    """Joint trajectories of a `TabletopTask`'s options (module docstring)."""

    def __init__(self, task: TabletopTask, kinematics: ArmKinematics, dt_s: float = 0.1) -> None:
        steps = [task.option_s, task.pause_s, task.transit_s, task.vertical_s]
        if not (math.isfinite(dt_s) and dt_s > 0) or any(
            abs(s / dt_s - round(s / dt_s)) > 1e-9 for s in steps
        ):
            raise PlanningError(f"dt_s must divide the task's option timing, got {dt_s!r}")
        self.task, self.kinematics, self.dt_s = task, kinematics, float(dt_s)
        self.home_q = np.asarray(task.start_q_rad, dtype=np.float64)
        _, rot = kinematics.ee_pose(self.home_q)
        ik = DampedLeastSquaresIK(kinematics, max_iters=200)
        self.keyposes: dict[str, tuple[Array, Array]] = {}
        """Option -> (joint angles above its target, at its target) (7,) rad each."""
        for option in task.options:
            if option == HOME:
                continue
            target = np.asarray(task.target_world_m(option), dtype=np.float64)
            above = ik.solve(self.home_q, target + np.array([0.0, 0.0, task.approach_m]), rot)
            at = ik.solve(above.q_rad, target, rot)
            worst = max(above.pos_error_m, at.pos_error_m)
            if worst > IK_TOLERANCE_M:
                raise PlanningError(
                    f"task {task.name!r}: option {option!r} is out of reach (IK error {worst} m)"
                )
            self.keyposes[option] = (above.q_rad, at.q_rad)
        self._lengths: dict[tuple[str, str], float] = {}

    def rest_q(self, location: str) -> Array:
        """Joint angles (7,) where the arm rests after option `location` (``home``: home)."""
        return self.home_q if location == HOME else self.keyposes[location][0]

    def motion(self, option: str, q_from: Array) -> Array:
        """Waypoints (option_s / dt_s, 7) of `option` from rest at q_from, at times dt_s, 2 dt_s,
        …, option_s after the option's start (the first pause_s hold q_from)."""
        t, n = self.task, self._n
        parts = [np.repeat(np.asarray(q_from, dtype=np.float64)[None], n(t.pause_s), axis=0)]
        if option == HOME:
            parts.append(_min_jerk(q_from, self.home_q, n(t.transit_s)))
            hold = t.option_s - t.pause_s - t.transit_s
            parts.append(np.repeat(self.home_q[None], n(hold), axis=0))
        else:
            above, at = self.keyposes[option]
            parts += [
                _min_jerk(q_from, above, n(t.transit_s)),
                _min_jerk(above, at, n(t.vertical_s)),
                np.repeat(at[None], n(t.vertical_s), axis=0),
                _min_jerk(at, above, n(t.vertical_s)),
            ]
        return np.vstack(parts)

    def _n(self, seconds: float) -> int:
        return round(seconds / self.dt_s)

    def extend(self, plan: Trajectory, option: str, t_start_s: float) -> Trajectory:
        """`plan` up to t_start_s (s, on its waypoint grid), then `option` from its waypoint
        there; the new option's pause begins at t_start_s."""
        keep = plan.t_s <= t_start_s + 1e-9
        if not keep.any() or abs(plan.t_s[keep][-1] - t_start_s) > 1e-6:
            raise PlanningError(f"the plan has no waypoint at t = {t_start_s} s to extend from")
        q_from = plan.waypoints_rad[keep][-1]
        wp = self.motion(option, q_from)
        t = t_start_s + self.dt_s * np.arange(1, len(wp) + 1, dtype=np.float64)
        return Trajectory(
            np.vstack([plan.waypoints_rad[keep], wp]), np.concatenate([plan.t_s[keep], t])
        )

    def hold(self, q: Array, t_start_s: float, until_s: float) -> Trajectory:
        """Rest at q (7,) from t_start_s to until_s (at least one dt_s later), every dt_s."""
        n = max(1, round((until_s - t_start_s) / self.dt_s))
        t = t_start_s + self.dt_s * np.arange(n + 1, dtype=np.float64)
        return Trajectory(np.repeat(np.asarray(q, dtype=np.float64)[None], n + 1, axis=0), t)

    def sequence_plan(
        self, options: Sequence[str], t_start_s: float = 0.0, q_start: Array | None = None
    ) -> Trajectory:
        """The options one after another from rest at q_start (None: home) at t_start_s,
        then rest until the task's duration_s (at least the last option's end)."""
        q0 = self.home_q if q_start is None else np.asarray(q_start, dtype=np.float64)
        plan = self.hold(q0, t_start_s, t_start_s + self.dt_s)
        plan = Trajectory(plan.waypoints_rad[:1], plan.t_s[:1])
        t = t_start_s
        for option in options:
            plan = self.extend(plan, option, t)
            t += self.task.option_s
        rest = self.hold(plan.waypoints_rad[-1], t, max(self.task.duration_s, t + self.dt_s))
        return Trajectory(
            np.vstack([plan.waypoints_rad, rest.waypoints_rad[1:]]),
            np.concatenate([plan.t_s, rest.t_s[1:]]),
        )

    def path_length_m(self, location: str, option: str) -> float:
        """EE path length (m) of `option` from rest after `location`, sampled every
        waypoint_dt_s of the task (the grid the path feature is taken on); cached."""
        key = (location, option)
        if key not in self._lengths:
            start = self.rest_q(location)
            every = round(self.task.waypoint_dt_s / self.dt_s)
            grid = np.vstack([start[None], self.motion(option, start)[every - 1 :: every]])
            pos = self.kinematics.ee_positions(grid)
            self._lengths[key] = float(np.linalg.norm(np.diff(pos, axis=0), axis=1).sum())
        return self._lengths[key]


class TabletopModel:
    """The option-sequence MDP of a `TabletopTask` under weights θ (module docstring)."""

    def __init__(self, planner: OptionPlanner, theta: Sequence[float] | Array) -> None:
        self.planner, self.task = planner, planner.task
        self.theta = np.asarray(theta, dtype=np.float64)
        if self.theta.shape != (len(self.task.feature_names),):
            raise PlanningError(f"theta must have shape (4,), got {self.theta.shape}")

    def initial(self) -> TableState:
        return self.task.initial_state()

    def available(self, state: TableState) -> tuple[str, ...]:
        return self.task.available(state)

    def step(self, state: TableState, option: str) -> tuple[TableState, float]:
        after = self.task.apply(state, option)
        reward = -self.theta[0] * self.planner.path_length_m(state.location, option)
        if after.done:
            unplaced, untidy = self.task.outcome_features(after)
            reward -= self.theta[1] * unplaced + self.theta[2] * untidy
        return after, float(reward)


def best_sequence(model: OptionModel[State]) -> tuple[tuple[str, ...], float]:
    """The sequence with the highest return from ``model.initial()`` and that return, by
    exhaustive search (ties: the first option in ``available`` order)."""
    return _Solver(model).solve(model.initial())


def best_option(model: OptionModel[State], state: State) -> str:
    """The first option of the best continuation from `state` (ties: ``available`` order)."""
    sequence, _ = _Solver(model).solve(state)
    if not sequence:
        raise PlanningError("the state is terminal: no option to advise")
    return sequence[0]


class _Solver(Generic[State]):
    """Exhaustive search of an option model, memoised per state (states must be hashable)."""

    def __init__(self, model: OptionModel[State]) -> None:
        self.model = model
        self.memo: dict[State, tuple[tuple[str, ...], float]] = {}

    def solve(self, state: State) -> tuple[tuple[str, ...], float]:
        if state in self.memo:
            return self.memo[state]
        best: tuple[tuple[str, ...], float] | None = None
        for option in self.model.available(state):
            after, reward = self.model.step(state, option)
            rest, value = self.solve(after)
            if best is None or reward + value > best[1]:
                best = ((option, *rest), reward + value)
        out = best if best is not None else ((), 0.0)
        self.memo[state] = out
        return out
