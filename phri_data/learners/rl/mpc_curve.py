"""Learning curves on the task model: the final normalised distance to the goal per iteration.

`model_iteration_curve` runs K iterations (episodes) of a collaborative task on the task's own
model — the virtual impedance model `CollaborativeTask.step` with the task's reference human
`CollaborativeTask.human_force` plus N(0, noise_N²) per axis and step (default 2 N, the simulated
humans' force noise; so no iteration repeats pre-training's noise-free human) — for `mpc`,
`gp-q` and `mpc-gp-q`, each learner's agent carrying what it learnt from one iteration to the
next (`GPQAgent.start_episode`; `mpc` learns nothing; `mpc-gp-q` pre-trains before the first).
Per iteration it records ‖p_T − x_d‖ / ‖p_0 − x_d‖, the EE's distance to the goal after the
episode's last RL step over its distance at the start (the task's start position). No arm, no
simulated person: the learner side of the issue-14 comparison; sessions with the arm are
``phri record --episodes K``.

Each learner draws from its own ``default_rng(seed)``; the human noise comes from
``default_rng([seed, 1])`` for every learner, so all see the same noise (a paired comparison).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Final

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError
from phri_data.learners.rl.agent import GPQAgent
from phri_data.learners.rl.gp_q import gpq_settings
from phri_data.learners.rl.mpc_gp_q import MPCGPQLearner, MPCLearner, model_episode
from phri_data.tasks import TASKS
from phri_data.tasks.collaborative import CollaborativeTask

Array = NDArray[np.float64]

CURVE_LEARNERS: Final = ("mpc", "gp-q", "mpc-gp-q")
MAX_ITERATIONS: Final = 10_000
MAX_NOISE_N: Final = 100.0


def _agent(
    name: str,
    task: CollaborativeTask,
    rng: np.random.Generator,
    params: Mapping[str, str],
) -> GPQAgent:
    if name == "gp-q":
        agent = GPQAgent(gpq_settings("gp-q", task.max_robot_force_N, task.rl_dt_s, **dict(params)))
        agent.reset(rng)
        return agent
    factories: dict[str, type[MPCLearner]] = {"mpc": MPCLearner, "mpc-gp-q": MPCGPQLearner}
    factory = factories.get(name)
    if factory is None:
        raise LearnerError(
            f"model iteration curve: learner must be one of {', '.join(CURVE_LEARNERS)}, "
            f"got {name!r}"
        )
    return factory(**dict(params)).model_agent(task, rng, task.initial_state())


def model_iteration_curve(
    task_name: str = "reach",
    iterations: int = 10,
    *,
    seed: int = 0,
    noise_N: float = 2.0,
    learners: Sequence[str] = CURVE_LEARNERS,
    params: Mapping[str, Mapping[str, str]] | None = None,
) -> dict[str, Array]:
    """Final normalised distance to the goal (iterations,) per learner (see the module
    docstring); params: per learner name, its keyword settings (text or numbers)."""
    task = TASKS.get(task_name)
    if not isinstance(task, CollaborativeTask):
        raise LearnerError(f"model iteration curve: task {task_name!r} is not a collaborative task")
    if isinstance(iterations, bool) or not isinstance(iterations, int):
        raise LearnerError(
            f"model iteration curve: iterations must be an integer, got {iterations!r}"
        )
    if not 1 <= iterations <= MAX_ITERATIONS:
        raise LearnerError(
            f"model iteration curve: iterations must be in [1, {MAX_ITERATIONS}], got {iterations}"
        )
    if not (np.isfinite(noise_N) and 0.0 <= noise_N <= MAX_NOISE_N):
        raise LearnerError(
            f"model iteration curve: noise_N must be in [0, {MAX_NOISE_N:g}] N, got {noise_N!r}"
        )
    start = task.initial_state()
    d0 = float(np.linalg.norm(start[:3] - np.asarray(task.goal_pos_world_m)))
    out: dict[str, Array] = {}
    for name in learners:
        rng = np.random.default_rng(seed)
        noise_rng = np.random.default_rng([seed, 1])
        agent = _agent(name, task, rng, (params or {}).get(name, {}))
        curve = np.zeros(iterations)
        for k in range(iterations):
            if k > 0:
                agent.start_episode(rng)
            _, dist, _ = model_episode(agent, task, start, noise_N=noise_N, noise_rng=noise_rng)
            curve[k] = dist / d0
        out[name] = curve
    return out
