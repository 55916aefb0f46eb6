"""`mcts`: option-level Monte-Carlo tree search with UCB1 over episodes, with human advice.

A sequential task (`phri_data.tasks.tabletop`) is a sequence of options. The high level learns
which sequence to run by MCTS (`phri_data.learners.options.mcts`: UCB1 selection V_i/N_i +
c √(ln N / N_i) on min–max normalised returns, expansion, random rollout, backup; Kocsis &
Szepesvári 2006, Auer et al. 2002), one iteration per episode, on the real arm: the episode's
decisions walk the tree, and its return is backed up when it ends. The low level executes each
option with the existing planner and servo: a minimum-jerk joint trajectory between IK
keyposes (`phri_data.planning.options.OptionPlanner`), appended to the plan at the decision.

Decisions. Decision k (0, 1, …) is taken at t_k = k·option_s + pause_s (s), at the end of the
option's pause (`TabletopTask`: 4 s options, 0.5 s pause), on the first interaction sample at
or after t_k; the options available are the task's preconditions (`TabletopTask.available`)
for the state the executed options planned. After ``home`` the arm stays home.

Advice. With ``feedback_probability`` p > 0 the learner asks the simulated adviser
(`phri_data.humans.adviser.SimulatedAdviser`: right with probability ``advice_accuracy``,
heard ``advice_latency_s`` later; the person's best option is the θ*-optimal continuation of
the task's `TabletopModel`) at the start of every pause, t_k − pause_s. If the answer arrives
by t_k, the learner takes it with probability p — the advised option is executed and added to
the tree as a child (the feedbackProbability of the advice scheme); otherwise MCTS decides.
Every answer is logged as an `AdviceRecord` (`pop_advice`, the session's /human/advice topic),
late ones too. p = 0 (the default) asks nobody. One uniform draw per decision decides whether
advice is taken (when p > 0), one more is the tree walk's; the adviser draws from its own
generator, spawned from the one given to `reset`.

Return. The episode's return is the task's, −θ*ᵀΦ(ξ) (`LearnerContext.theta_star`,
`features`), of the executed joint angles ξ at the task's waypoint grid (t = 0: the start;
then the interaction samples that fall on the grid, as the sessions table's
``episode_return``), computed at the last sample of the task's duration (or at the next
``reset`` if the session ended earlier). An episode succeeds when `TabletopTask.succeeded`
holds for ξ.

Episodes. `reset` with ``context.episode == 0`` (or another task) starts a new tree; with
``episode > 0`` it backs up the previous episode if that is still pending and keeps the tree
(what was learnt).
``theta_`` stays θ0: MCTS learns a sequence, not weights (the θ metrics say nothing about it).
``deformed_`` stays None; `act` returns None (plan-following).

Parameters (numbers may be given as text): exploration = √2 (UCB1's c), feedback_probability =
0 (in [0, 1]), advice_accuracy = 0.9 and advice_latency_s = 0.3 s (the adviser's defaults,
`phri_data.humans.adviser`).
"""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np

from phri_data.errors import LearnerError
from phri_data.humans.adviser import Advice, SimulatedAdviser
from phri_data.learners.base import Array, LearnerContext, Observation
from phri_data.learners.options.mcts import DEFAULT_EXPLORATION, OptionTree, TreeWalk
from phri_data.learners.rl.params import as_float
from phri_data.planning.options import OptionPlanner, TabletopModel, best_option
from phri_data.planning.trajectory import Trajectory
from phri_data.robot.kinematics import ArmKinematics
from phri_data.schema.advice import AdviceRecord
from phri_data.tasks import TASKS, TabletopTask
from phri_data.tasks.tabletop import HOME, TableState

Number = float | int | str
NS_PER_S: Final = 1_000_000_000
TIME_TOL_S: Final = 1e-6
MAX_EXPLORATION: Final = 100.0
"""Largest UCB1 constant accepted (returns are normalised to [0, 1])."""


class MCTSLearner:
    """`mcts` (see the module docstring)."""

    name = "mcts"

    def __init__(
        self,
        exploration: Number = DEFAULT_EXPLORATION,
        feedback_probability: Number = 0.0,
        advice_accuracy: Number = 0.9,
        advice_latency_s: Number = 0.3,
    ) -> None:
        n = self.name
        self.exploration = as_float(n, "exploration", exploration)
        self.feedback_probability = as_float(n, "feedback_probability", feedback_probability)
        self.advice_accuracy = as_float(n, "advice_accuracy", advice_accuracy)
        self.advice_latency_s = as_float(n, "advice_latency_s", advice_latency_s)
        for key, given, value, high in (
            ("exploration", exploration, self.exploration, MAX_EXPLORATION),
            ("feedback_probability", feedback_probability, self.feedback_probability, 1.0),
            ("advice_accuracy", advice_accuracy, self.advice_accuracy, 1.0),
        ):
            if not 0.0 <= value <= high:
                raise LearnerError(f"{n}: {key} must be in [0, {high:g}], got {given!r}")
        if not 0.0 <= self.advice_latency_s <= 60.0:
            raise LearnerError(
                f"{n}: advice_latency_s must be in [0, 60] s, got {advice_latency_s!r}"
            )
        self.theta_: Array | None = None
        self.plan_version_ = 0
        self.deformed_: Trajectory | None = None
        self.tree_: OptionTree | None = None
        self.history_: list[dict[str, Any]] = []
        """One entry per finished episode: episode, options, return, success, advice taken."""
        self.episode_ = 0
        self._context: LearnerContext | None = None
        self._task: TabletopTask | None = None
        self._planner: OptionPlanner | None = None
        self._planners: dict[str, OptionPlanner] = {}
        self._kinematics: ArmKinematics | None = None
        self._model: TabletopModel | None = None
        self._rng: np.random.Generator | None = None
        self._adviser: SimulatedAdviser[TableState] | None = None
        self._walk: TreeWalk | None = None
        self._plan: Trajectory | None = None
        self._state: TableState | None = None
        self._options: list[str] = []
        self._choices: list[str] = []
        self._grid: dict[int, Array] = {}
        self._advice: Advice | None = None
        self._advice_taken = 0
        self._pending: list[AdviceRecord] = []

    def applies_to(self, task_kind: str) -> bool:
        return task_kind == "sequential"

    # ---- episode --------------------------------------------------------------------------

    def reset(self, context: LearnerContext, rng: np.random.Generator) -> None:
        task = TASKS.get(context.task_name)
        if context.task_kind != "sequential" or not isinstance(task, TabletopTask):
            raise LearnerError(
                f"learner {self.name!r} applies to sequential tasks only, got "
                f"{context.task_kind} task {context.task_name!r}"
            )
        if context.episode > 0 and self.tree_ is not None and self._task is task:
            self._finish_episode()
        else:
            self.tree_ = OptionTree(self.exploration)
            self.history_ = []
        if self._kinematics is None:
            self._kinematics = ArmKinematics()
        if task.name not in self._planners:
            self._planners[task.name] = OptionPlanner(task, self._kinematics)
        planner = self._planners[task.name]
        model = TabletopModel(planner, context.theta_star)
        self._context, self._task, self._planner, self._model = context, task, planner, model
        self._rng = rng
        self._adviser = None
        if self.feedback_probability > 0.0:
            self._adviser = SimulatedAdviser(self.advice_accuracy, self.advice_latency_s)
            self._adviser.reset(lambda s: best_option(model, s), rng.spawn(1)[0])
        self.episode_ = context.episode
        self.theta_ = np.array(context.theta0, dtype=np.float64)
        self.deformed_ = None
        self._walk = self.tree_.walk() if self.tree_ is not None else None
        self._state = task.initial_state()
        self._options, self._choices = [], []
        self._grid = {0: np.asarray(task.start_q_rad, dtype=np.float64)}
        self._advice_taken = 0
        self._pending = []
        self._plan = planner.hold(planner.home_q, 0.0, task.pause_s)
        self.plan_version_ = 1
        self._ask(0.0)

    def _require(self) -> tuple[TabletopTask, OptionPlanner, TableState, Trajectory]:
        if self._task is None or self._planner is None or self._state is None or self._plan is None:
            raise LearnerError(f"learner {self.name!r} used before reset()")
        return self._task, self._planner, self._state, self._plan

    def observe(self, obs: Observation) -> None:
        task, _, state, _ = self._require()
        q = np.asarray(obs.q_rad, dtype=np.float64)
        t = float(obs.t_s)
        if q.shape != (7,) or not np.all(np.isfinite(q)) or not math.isfinite(t):
            raise LearnerError(f"{self.name}: observation at t={obs.t_s} has no finite q (7,)")
        k = round(t / task.waypoint_dt_s)
        if abs(t - k * task.waypoint_dt_s) < TIME_TOL_S and t <= task.duration_s + TIME_TOL_S:
            self._grid[k] = q.copy()
        if not state.done and t >= self._decision_time() - TIME_TOL_S:
            self._decide()
        if t >= task.duration_s - TIME_TOL_S:
            self._finish_episode()

    def _decision_time(self) -> float:
        task, _, state, _ = self._require()
        return state.n_options * task.option_s + task.pause_s

    def _ask(self, t_s: float) -> None:
        """Ask the adviser about the decision whose pause starts at t_s."""
        self._advice = None
        if self._adviser is not None and self._state is not None and not self._state.done:
            assert self._task is not None
            self._advice = self._adviser.advise(t_s, self._state, self._task.available(self._state))

    def _decide(self) -> None:
        task, planner, state, plan = self._require()
        assert self._rng is not None
        t_d = self._decision_time()
        available = task.available(state)
        advice, taken = self._advice, False
        in_time = advice is not None and advice.arrives_s <= t_d + TIME_TOL_S
        if self._adviser is not None:
            u = float(self._rng.random())
            taken = in_time and u < self.feedback_probability
        advised = advice.option if taken and advice is not None else None
        if self._walk is not None and not self._walk.done:
            option, how = self._walk.choose(available, self._rng, advised)
        else:  # the episode's return is already backed up: go home
            option, how = HOME, "rest"
        self._advice_taken += int(taken)
        if advice is not None:
            self._record_advice(advice, len(self._options), t_d, in_time, taken, option)
        self._state = task.apply(state, option)
        self._options.append(option)
        self._choices.append(how)
        self._plan = planner.extend(plan, option, t_d - task.pause_s)
        self.plan_version_ += 1
        if option != HOME:
            self._ask(t_d - task.pause_s + task.option_s)
        else:
            self._advice = None
            self._plan = self._rest(self._plan)

    def _rest(self, plan: Trajectory) -> Trajectory:
        """`plan` with home held until the task's duration."""
        task, planner, _, _ = self._require()
        end = float(plan.t_s[-1])
        if end >= task.duration_s - TIME_TOL_S:
            return plan
        rest = planner.hold(plan.waypoints_rad[-1], end, task.duration_s)
        return Trajectory(
            np.vstack([plan.waypoints_rad, rest.waypoints_rad[1:]]),
            np.concatenate([plan.t_s, rest.t_s[1:]]),
        )

    def _record_advice(
        self, advice: Advice, decision: int, t_d: float, in_time: bool, taken: bool, chosen: str
    ) -> None:
        log_s = t_d if in_time else advice.arrives_s
        self._pending.append(
            AdviceRecord(
                t_ns=round(log_s * NS_PER_S),
                decision=decision,
                option=advice.option,
                correct=advice.correct,
                requested_t_ns=round(advice.requested_s * NS_PER_S),
                arrived_t_ns=round(advice.arrives_s * NS_PER_S),
                late=not in_time,
                taken=taken,
                chosen=chosen,
            )
        )
        self._pending.sort(key=lambda r: r.t_ns)

    def pop_advice(self, t_s: float) -> list[AdviceRecord]:
        """The advice records logged at or before t_s (s), in log-time order, once each."""
        cut = round(t_s * NS_PER_S)
        out = [r for r in self._pending if r.t_ns <= cut]
        self._pending = [r for r in self._pending if r.t_ns > cut]
        return out

    def _finish_episode(self) -> None:
        """Back up the episode's return (once) and note its outcome."""
        walk, context, task = self._walk, self._context, self._task
        if walk is None or walk.done or context is None or task is None:
            return
        xi = np.array([self._grid[k] for k in sorted(self._grid)])
        if len(xi) < 2:
            xi = np.vstack([xi, xi])
        ret = -float(np.dot(context.theta_star, context.features(xi)))
        assert self._kinematics is not None
        success = task.succeeded(xi, self._kinematics)
        walk.backup(ret)
        self.history_.append(
            {
                "episode": self.episode_,
                "options": list(self._options),
                "choices": list(self._choices),
                "return": ret,
                "success": success,
                "advice_taken": self._advice_taken,
            }
        )

    # ---- protocol -------------------------------------------------------------------------

    def plan(self) -> Trajectory:
        if self._plan is None:
            raise LearnerError(f"learner {self.name!r} used before reset()")
        return self._plan

    def act(self, obs: Observation) -> Array | None:
        return None

    def learnt_sequence(self) -> tuple[str, ...]:
        """The tree's greedy sequence (`OptionTree.greedy`); empty before any backup."""
        if self.tree_ is None or self._task is None:
            return ()
        task = self._task

        def available(prefix: tuple[str, ...]) -> tuple[str, ...]:
            state = task.initial_state()
            for option in prefix:
                state = task.apply(state, option)
            return task.available(state)

        return self.tree_.greedy(available)

    def state_dict(self) -> dict[str, Any]:
        successes = [h["episode"] for h in self.history_ if h["success"]]
        out: dict[str, Any] = {
            "name": self.name,
            "exploration": self.exploration,
            "feedback_probability": self.feedback_probability,
            "advice_accuracy": self.advice_accuracy,
            "advice_latency_s": self.advice_latency_s,
            "theta": None if self.theta_ is None else [float(v) for v in self.theta_],
            "episode": self.episode_,
            "options": list(self._options),
            "choices": list(self._choices),
            "learnt_sequence": list(self.learnt_sequence()),
            "episodes_done": len(self.history_),
            "first_success_episode": successes[0] if successes else None,
            "history": [dict(h) for h in self.history_],
        }
        if self.tree_ is not None:
            out["tree"] = self.tree_.state_dict()
        return out


def pending_advice(learner: object, t_s: float) -> list[AdviceRecord]:
    """The advice an option learner logged by t_s (s) (`MCTSLearner.pop_advice`); [] for a
    learner without an adviser."""
    pop = getattr(learner, "pop_advice", None)
    return list(pop(t_s)) if callable(pop) else []
