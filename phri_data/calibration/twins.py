"""Twins: one fitted human per study participant (``phri calibrate --per-participant``).

Each participant of the fitted condition gets its own fit (`run_cma`) on that participant's
sessions only (CoRL 2017: 2 attempts of each of the fitted tasks). A twin is one person, so its
``participant_spread`` is 0 (not fitted): its simulated sessions differ only in their noise
draws. It starts from ``start`` (e.g. the population fit's values) with step `START_SIGMA0`, or
from the centre of every range with `SIGMA0` when there is none. Every twin has its own journal
(``twins/<participant>/journal.jsonl``) and its parameter file (``twins/<participant>.json``) is
written as soon as its fit ends, so a killed run keeps every finished twin and resumes the one
in progress. ``twins.json`` indexes them for ``phri evaluate --mode closed-loop --twins``::

    {"format": "phri-data twins 1", "model": "rational",
     "twins": {"corl2017-p03": "twins/corl2017-p03.json", ...}}
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from phri_data.calibration.fit import (
    CalibrationRequest,
    Population,
    ProgressCallback,
    check_request,
    journal_spec,
    population_size,
    run_cma,
    score,
    study_profile,
)
from phri_data.calibration.journal import JOURNAL_NAME, Journal
from phri_data.calibration.loss import MetricDistance
from phri_data.calibration.sessions import metrics_by_task, real_sessions
from phri_data.calibration.space import FIT_RANGES, fit_space
from phri_data.errors import ConfigError
from phri_data.humans.params_file import TWINS_FORMAT, HumanParamsFile
from phri_data.store.atomic import atomic_write_bytes

TWINS_INDEX: Final = "twins.json"
FIXED: Final = (("participant_spread", 0.0),)
"""A twin is one person: no spread of participants around it."""


@dataclass(frozen=True)
class Twin:
    """One participant's fit: values, loss, distances and the sessions it was fitted on."""

    participant: str
    values: dict[str, float]
    loss: float
    distances: list[MetricDistance]
    session_ids: tuple[str, ...]
    file: Path


def calibrate_twins(
    request: CalibrationRequest,
    start: dict[str, float] | None = None,
    progress: ProgressCallback | None = None,
) -> list[Twin]:
    """Fit a twin per participant of `request.condition` (module docstring); writes each twin's
    file as it finishes and ``twins.json`` at the end."""
    from phri_data.datasets.reader import open_dataset
    from phri_data.executors import make_executor
    from phri_data.humans import HUMANS

    check_request(request)
    executor = make_executor(request.executor, request.jobs)
    dataset = open_dataset(request.dataset)
    real = real_sessions(dataset, condition=request.condition, tasks=request.tasks)
    names = request.fit or tuple(r.name for r in FIT_RANGES if r.name != "participant_spread")
    if "participant_spread" in names:
        raise ConfigError("--fit participant_spread: a twin is one person (its spread is 0)")
    space = fit_space(names, HUMANS.get(request.human)().params_dict())
    popsize = population_size(request, len(space))
    profile = request.profile or study_profile(dataset, real)
    people = sorted({s.participant for s in real})
    total = len(people) * (request.budget // popsize) * popsize
    twins = []
    for k, person in enumerate(people):
        mine = [s for s in real if s.participant == person]
        tasks = tuple(dict.fromkeys(s.task for s in mine))
        population = Population(
            request.human, FIXED, profile, request.seed, request.participants, tasks
        )
        spec = {
            **journal_spec(request, mine, space, population, popsize, start),
            "participant": person,
        }
        folder = request.out / "twins" / person
        folder.mkdir(parents=True, exist_ok=True)
        journal = Journal.open(folder / JOURNAL_NAME, spec, fresh=request.overwrite)
        offset = k * total // len(people)

        def step(done: int, _total: int, offset: int = offset) -> None:
            if progress is not None:
                progress(offset + done, total)

        real_by_task = metrics_by_task(mine, tasks)
        values = run_cma(
            space, population, real_by_task, journal, popsize, request, executor, step, start
        )
        best = score(values, population, real_by_task, executor)
        twin = Twin(
            participant=person,
            values={**values, **dict(FIXED)},
            loss=best.loss,
            distances=best.distances,
            session_ids=tuple(s.session_id for s in mine),
            file=request.out / "twins" / f"{person}.json",
        )
        _write_twin(twin, spec, len(journal.entries))
        twins.append(twin)
    _write_index(request, twins)
    return twins


def _write_twin(twin: Twin, spec: dict[str, Any], evaluations: int) -> None:
    doc = HumanParamsFile(
        model=spec["human"],
        params=twin.values,
        calibration={
            "participant": twin.participant,
            "fitted_on": {"condition": spec["condition"], "session_ids": list(twin.session_ids)},
            "profile": spec["profile"],
            "arm": spec["arm"],
            "simulated_sessions_per_task": spec["participants"],
            "seed": spec["seed"],
            "evaluations": evaluations,
            "loss": float(f"{twin.loss:.6g}"),
        },
    )
    atomic_write_bytes(twin.file, doc.to_json())


def _write_index(request: CalibrationRequest, twins: Sequence[Twin]) -> None:
    doc = {
        "format": TWINS_FORMAT,
        "model": request.human,
        "twins": {t.participant: f"twins/{t.participant}.json" for t in twins},
    }
    text = json.dumps(doc, indent=2, sort_keys=True) + "\n"
    atomic_write_bytes(request.out / TWINS_INDEX, text.encode())
