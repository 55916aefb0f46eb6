"""`phri calibrate`: fit a simulated human to the real sessions of an imported study.

The fit (`calibrate`):

1. The real sessions: every participant session of `condition` (CoRL 2017: ``A``, impedance
   control without learning) per task, and their behaviour (`phri_data.calibration.behaviour`).
2. A candidate parameter set θ_h (unit coordinates u, `phri_data.calibration.space`) is scored
   by simulating `participants` sessions per task with learner ``none`` under the study's
   learner profile (the study robot's plan) and the human's parameters at θ_h; participant i
   of a task is drawn with ``SeedSequence([seed, i])`` around θ_h (`participant_spread` is
   fitted too), so every candidate meets the same draws: the loss is a deterministic function
   of u (common random numbers). loss(u) = `phri_data.calibration.loss.total_loss`.
3. CMA-ES (Hansen's `cma`, bounds [0, 1] per coordinate, start at the centre of every range,
   σ₀ = `SIGMA0`, seed = seed + 1 since `cma` reads 0 as "random") proposes candidates one
   generation at a time; all sessions of a generation run on the executor together
   (``--jobs``, process or Ray). It stops after `budget` evaluations (whole generations).
4. The best candidate in the journal is simulated once more, and every condition of the fitted
   tasks is simulated with it under its own learner (`phri_data.calibration.validate`: the
   fitted condition's means, the held-out conditions and the ratios between them); its file,
   report, plots and per-session table are written (`phri_data.calibration.report`).

Every evaluation is in the journal (`phri_data.calibration.journal`): a killed calibration
resumes where it stopped, and only the finished fit writes the parameter file, atomically.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np

from phri_data.calibration.journal import JOURNAL_NAME, Journal
from phri_data.calibration.loss import MetricDistance, task_distances, total_loss
from phri_data.calibration.sessions import (
    RealSession,
    SimulationJob,
    metrics_by_task,
    real_sessions,
    simulate,
)
from phri_data.calibration.space import FitRange, fit_space, values_of
from phri_data.calibration.validate import Validation, validate
from phri_data.errors import ConfigError

SIGMA0: Final = 0.3
"""Initial CMA-ES step size in unit coordinates: a third of every range."""
START_SIGMA0: Final = 0.15
"""Initial step from a given start (`--start`): half of `SIGMA0`, around a good guess."""
MIN_GENERATIONS: Final = 2
"""A budget must allow this many generations: one gives CMA-ES nothing to adapt."""
MAX_PARTICIPANTS: Final = 1000
MAX_BUDGET: Final = 100_000
"""Most evaluations of one fit: about three days at 30 sessions an evaluation on 2 cores."""
JOURNAL_FORMAT: Final = "phri-data calibration journal 1"

ProgressCallback = Callable[[int, int], None]


@dataclass(frozen=True)
class CalibrationRequest:
    """What to fit and how (the options of ``phri calibrate``)."""

    dataset: Path
    out: Path
    human: str = "rational"
    condition: str = "A"
    tasks: tuple[str, ...] | None = None
    fit: tuple[str, ...] | None = None
    participants: int = 10
    budget: int = 330
    popsize: int = 0
    """Candidates per generation; 0: CMA-ES's default 4 + ⌊3 ln D⌋ for D fitted parameters."""
    seed: int = 0
    profile: str | None = None
    """Learner profile of the simulated robot; None: the study's (`PROFILE_OF_SOURCE`)."""
    jobs: int = 1
    executor: str = "process"
    overwrite: bool = False
    """Replace a journal at `out` (after every input is checked) instead of resuming it."""


@dataclass(frozen=True)
class Population:
    """The simulated participants of one candidate: their human and the sessions to run."""

    human: str
    base: tuple[tuple[str, float], ...]
    profile: str
    seed: int
    participants: int
    tasks: tuple[str, ...]

    def jobs(self, values: dict[str, float]) -> list[SimulationJob]:
        """One `SimulationJob` per task × participant for fitted `values`."""
        overrides = tuple(sorted({**dict(self.base), **values}.items()))
        return [
            SimulationJob(task, "none", self.human, overrides, self.profile, self.seed, i)
            for task in self.tasks
            for i in range(self.participants)
        ]

    def arms(self) -> dict[str, str]:
        """The simulated arm of each task (`simulation_arm`: the studies' Jaco on study tasks)."""
        from phri_data.recorders.config import simulation_arm
        from phri_data.tasks import TASKS

        return {task: simulation_arm(TASKS.get(task)) for task in self.tasks}


@dataclass(frozen=True)
class CalibrationResult:
    """A finished fit: the best values, its loss and distances, the sessions behind them."""

    values: dict[str, float]
    loss: float
    evaluations: int
    resumed: int
    distances: list[MetricDistance]
    real: list[RealSession]
    simulated: list[dict[str, Any]] = field(default_factory=list)
    spec: dict[str, Any] = field(default_factory=dict)
    validation: Validation | None = None
    """Every condition of the dataset's fitted tasks, simulated with the fitted human."""


def calibrate(
    request: CalibrationRequest,
    progress: ProgressCallback | None = None,
    start: dict[str, float] | None = None,
) -> CalibrationResult:
    """Fit (module docstring); writes ``out/journal.jsonl`` as it goes, returns the result.
    ``start``: values to start from (e.g. an earlier fit), with step `START_SIGMA0`.

    The caller writes the parameter file and report (`phri_data.calibration.report`)."""
    from phri_data.datasets.reader import open_dataset
    from phri_data.executors import make_executor
    from phri_data.humans import HUMANS

    check_request(request)
    executor = make_executor(request.executor, request.jobs)
    dataset = open_dataset(request.dataset)
    real = real_sessions(dataset, condition=request.condition, tasks=request.tasks)
    tasks = tuple(dict.fromkeys(s.task for s in real))
    model = HUMANS.get(request.human)()
    space = fit_space(request.fit, model.params_dict())
    population = Population(
        human=request.human,
        base=(),
        profile=request.profile or study_profile(dataset, real),
        seed=request.seed,
        participants=request.participants,
        tasks=tasks,
    )
    popsize = population_size(request, len(space))
    real_by_task = metrics_by_task(real, tasks)
    spec = journal_spec(request, real, space, population, popsize, start)
    request.out.mkdir(parents=True, exist_ok=True)
    journal = Journal.open(request.out / JOURNAL_NAME, spec, fresh=request.overwrite)
    resumed = len(journal.entries)
    values = run_cma(
        space, population, real_by_task, journal, popsize, request, executor, progress, start
    )
    best = score(values, population, real_by_task, executor)
    every = real_sessions(dataset, condition=None, tasks=tasks)
    validation = validate(
        every,
        {s.condition: s.learner for s in every},
        human=request.human,
        overrides=tuple(sorted(values.items())),
        profile=population.profile,
        participants=request.participants,
        seed=request.seed,
        fitted=[request.condition],
        executor=executor,
        known=dict(zip(best.jobs, best.rows, strict=True)),
    )
    for row, job in zip(best.rows, best.jobs, strict=True):
        row["task"], row["participant_index"] = job.task, job.index
    return CalibrationResult(
        values=values,
        loss=best.loss,
        evaluations=len(journal.entries),
        resumed=resumed,
        distances=best.distances,
        real=real,
        simulated=best.rows,
        spec=spec,
        validation=validation,
    )


def population_size(request: CalibrationRequest, dims: int) -> int:
    """Candidates per generation; ConfigError when the budget holds fewer than two."""
    popsize = request.popsize or 4 + int(3 * np.log(dims))
    if request.budget < MIN_GENERATIONS * popsize:
        raise ConfigError(
            f"--budget {request.budget}: too small to fit {dims} parameters; at least "
            f"{MIN_GENERATIONS * popsize} ({MIN_GENERATIONS} generations of {popsize})"
        )
    return popsize


def run_cma(
    space: Sequence[FitRange],
    population: Population,
    real: dict[str, list[dict[str, float]]],
    journal: Journal,
    popsize: int,
    request: CalibrationRequest,
    executor: Any,
    progress: ProgressCallback | None = None,
    start: dict[str, float] | None = None,
) -> dict[str, float]:
    """CMA-ES over `space` for `request.budget` evaluations (whole generations), every one in
    `journal`; starts at `start` (values, evaluated first so that the fit never ends worse
    than it, step `START_SIGMA0`; None: the centre of every range, step `SIGMA0`); returns the
    values of the journal's best candidate."""
    import cma

    x0 = (
        np.full(len(space), 0.5)
        if start is None
        else np.array([r.unit(start[r.name]) for r in space])
    )
    es = cma.CMAEvolutionStrategy(
        x0,
        SIGMA0 if start is None else START_SIGMA0,
        {
            "bounds": [0.0, 1.0],
            "seed": request.seed + 1,
            "popsize": popsize,
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
        },
    )
    generations = request.budget // popsize
    total = generations * popsize
    done = 0
    if start is not None:
        _evaluate([x0], space, population, real, journal, executor)
    for _ in range(generations):
        candidates = [np.asarray(x, dtype=np.float64) for x in es.ask()]
        losses = _evaluate(candidates, space, population, real, journal, executor)
        done += len(losses)
        if progress is not None:
            progress(done, total)
        es.tell(candidates, losses)
    best = journal.best()
    assert best is not None  # at least MIN_GENERATIONS generations ran
    return values_of(space, np.array(best[0]))


@dataclass(frozen=True)
class Scored:
    """One candidate's simulated sessions (`Population.jobs` order) against the real ones."""

    jobs: list[SimulationJob]
    rows: list[dict[str, Any]]
    distances: list[MetricDistance]
    loss: float


def score(
    values: dict[str, float],
    population: Population,
    real: dict[str, list[dict[str, float]]],
    executor: Any,
) -> Scored:
    """Simulate `population` at `values` once more and score it against `real` by task."""
    jobs = population.jobs(values)
    rows = list(executor.map_ordered(simulate, jobs))
    sim = sessions_by_task(population.tasks, population.participants, rows)
    distances = task_distances(real, sim)
    return Scored(jobs, rows, distances, total_loss(distances, sim))


def check_human(
    request: CalibrationRequest,
    params: dict[str, float],
    progress: ProgressCallback | None = None,
) -> Validation:
    """No fit: simulate every condition of the dataset's tasks with the human `request.human`
    at `params` (e.g. a human-parameter file fitted on another study) and compare."""
    from phri_data.datasets.reader import open_dataset
    from phri_data.executors import make_executor

    check_request(request)
    executor = make_executor(request.executor, request.jobs)
    dataset = open_dataset(request.dataset)
    every = real_sessions(dataset, condition=None, tasks=request.tasks)
    return validate(
        every,
        {s.condition: s.learner for s in every},
        human=request.human,
        overrides=tuple(sorted(params.items())),
        profile=request.profile or study_profile(dataset, every),
        participants=request.participants,
        seed=request.seed,
        fitted=[],
        executor=executor,
        progress=progress,
    )


def check_request(request: CalibrationRequest) -> None:
    """ConfigError naming the option of a value out of range."""
    if not 1 <= request.participants <= MAX_PARTICIPANTS:
        raise ConfigError(
            f"--participants must be between 1 and {MAX_PARTICIPANTS}, got {request.participants}"
        )
    if request.popsize != 0 and not 2 <= request.popsize <= 1000:
        raise ConfigError(
            f"--popsize must be 0 (auto) or between 2 and 1000, got {request.popsize}"
        )
    if not 1 <= request.budget <= MAX_BUDGET:
        raise ConfigError(f"--budget must be between 1 and {MAX_BUDGET}, got {request.budget}")
    if not 0 <= request.seed <= 2**31 - 2:
        raise ConfigError(f"--seed must be between 0 and {2**31 - 2}, got {request.seed}")
    if request.profile is not None:
        from phri_data.learners.profiles import PROFILES

        if request.profile not in PROFILES.names():
            valid = ", ".join(PROFILES.names())
            raise ConfigError(f"--profile {request.profile!r}: choose one of {valid}")


def _evaluate(
    candidates: Sequence[np.ndarray],
    space: Sequence[FitRange],
    population: Population,
    real: dict[str, list[dict[str, float]]],
    journal: Journal,
    executor: Any,
) -> list[float]:
    """The loss of every candidate: from the journal, or simulated (all at once) and recorded."""
    losses: list[float | None] = [journal.lookup(u.tolist()) for u in candidates]
    todo = [i for i, loss in enumerate(losses) if loss is None]
    jobs = [population.jobs(values_of(space, candidates[i])) for i in todo]
    flat = [job for group in jobs for job in group]
    results: Iterator[dict[str, Any]] = iter(executor.map_ordered(simulate, flat))
    per = len(population.tasks) * population.participants
    for i in todo:
        rows = [next(results) for _ in range(per)]
        sim = sessions_by_task(population.tasks, population.participants, rows)
        loss = total_loss(task_distances(real, sim), sim)
        journal.record(candidates[i].tolist(), loss)
        losses[i] = loss
    return [float(loss) for loss in losses if loss is not None]


def sessions_by_task(
    tasks: Sequence[str], participants: int, rows: Sequence[dict[str, Any]]
) -> dict[str, list[dict[str, float]]]:
    """Simulated rows in `Population.jobs` order, grouped by task."""
    return {t: list(rows[k * participants : (k + 1) * participants]) for k, t in enumerate(tasks)}


def study_profile(dataset: Any, real: Sequence[RealSession]) -> str:
    """The learner profile of the study the sessions come from (their ``source``)."""
    from phri_data.learners.profiles import PROFILE_OF_SOURCE

    sources = {str((dataset.session(s.session_id).row or {}).get("source")) for s in real}
    profiles = {PROFILE_OF_SOURCE.get(src) for src in sources}
    if len(profiles) != 1 or None in profiles:
        raise ConfigError(
            f"{dataset.path}: sessions of {', '.join(sorted(sources))} have no single study "
            "profile; choose one with --profile"
        )
    return str(profiles.pop())


def journal_spec(
    request: CalibrationRequest,
    real: Sequence[RealSession],
    space: Sequence[FitRange],
    population: Population,
    popsize: int,
    start: dict[str, float] | None = None,
) -> dict[str, Any]:
    """What the journal is of (module docstring of `journal`); JSON-able. The population's
    base overrides are part of it (a twin's fixed spread), and the start values when given."""
    real_text = json.dumps(
        [[s.session_id, s.metrics] for s in real], sort_keys=True, allow_nan=True
    )
    spec: dict[str, Any] = {
        "format": JOURNAL_FORMAT,
        "human": population.human,
        "condition": request.condition,
        "tasks": list(population.tasks),
        "real_sessions": len(real),
        "real_sha256": hashlib.sha256(real_text.encode()).hexdigest(),
        "fit": [[r.name, r.low, r.high, r.log] for r in space],
        "participants": population.participants,
        "seed": population.seed,
        "profile": population.profile,
        "arm": population.arms(),
        "popsize": popsize,
        "sigma0": SIGMA0,
        "base": [list(kv) for kv in population.base],
    }
    if start is not None:
        spec["start"] = {r.name: start[r.name] for r in space}
    return spec
