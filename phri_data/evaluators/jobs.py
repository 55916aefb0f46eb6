"""One evaluation job = one (session × learner); what a worker process receives and returns.

Jobs are small picklable values so that they run unchanged in-process (``jobs = 1``) or in a
spawned process pool; a job reads its own steps table (replay) or re-simulates its own session
(closed-loop). Nothing in a job depends on scheduling, so results are identical for any
``--jobs``.

Replay seeding: the learner's generator is the one the recorder gave the online learner,
child 3 of ``numpy.random.SeedSequence([seed, index])`` (`phri_data.recorders.setup`), so a
stochastic learner replayed on its own session sees the same random numbers it saw online.

Campaigns: the episodes of one campaign (`EvalJob.campaign_id`) are scored by one learner
object in episode order (`run_campaign`), so that what it learnt in episode e carries into
episode e + 1 in replay and closed loop as it did when they were recorded.

Imported study logs (sessions.parquet ``source`` other than ``"simulation"``,
`phri_data.importers`): their steps rows are the logged ~10 Hz samples themselves,
so replay feeds one observation per row (`phri_data.learners.observations.logged_samples`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import PhriDataError
from phri_data.evaluators.replay import ScoredRun

if TYPE_CHECKING:
    from phri_data.learners import Learner
    from phri_data.learners.base import LearnerContext, Observation
    from phri_data.learners.profiles import SessionLog
    from phri_data.schema.feedback import Feedback
    from phri_data.schema.records import StepBlock
    from phri_data.store.mcapfile.decode import DecodedSession

MODES: Final = ("replay", "closed-loop")
"""Evaluation modes (docs/metrics.md)."""

LEARNER_RNG_CHILD: Final = 3
"""Index of the learner's stream among the 4 children of SeedSequence([seed, index])."""


@dataclass(frozen=True)
class EvalJob:
    """What a worker needs to score one learner on one session.

    steps_path: the session's steps table (replay); config_json: its stored SessionConfig
    (closed-loop; replay reads block_s from it when present); theta_star (F,) the session's
    true weights (None: the task's); seed / index: the session's seed and index;
    learner_params: text settings for the learner (``--learner-param``, ``--combine``);
    logged: the steps are an imported study log's ~10 Hz samples (replay feeds one
    observation per row, `logged_samples`), not 1 kHz simulation samples;
    profile: the learner profile the replay's context is built with
    (`phri_data.learners.profiles`); mcap_path / condition: an imported session's MCAP and the
    learner standing for its study condition — replaying that learner also compares its
    θ̂(t) with the study robot's logged weights (`phri_data.evaluators.study_agreement`).
    """

    session_id: str
    learner: str
    task: str
    mode: str
    steps_path: str
    config_json: str | None
    seed: int
    index: int
    theta_star: tuple[float, ...] | None = None
    learner_params: tuple[tuple[str, str], ...] = ()
    logged: bool = False
    profile: str = "dense"
    mcap_path: str = ""
    condition: str = ""
    campaign_id: str = ""
    episode: int = 0
    feedback: tuple[Feedback, ...] = ()
    """The session's comparisons, demonstrations and e-stops (a replay gives them to a
    `FeedbackLearner`; closed loop re-simulates them)."""


@dataclass(frozen=True)
class JobOutcome:
    """A finished job: metric row values, θ̂(t) samples (t_s, θ̂ list or None), the comparison
    with the study robot (`study_agreement.agreement`, or None), or an error (one line, a
    `PhriDataError` raised in the worker; the parent re-raises it)."""

    session_id: str
    learner: str
    metrics: dict[str, Any] = field(default_factory=dict)
    t_s: list[float] = field(default_factory=list)
    theta: list[list[float]] | None = None
    error: str = ""
    study: dict[str, Any] | None = None


def run_campaign(jobs: tuple[EvalJob, ...]) -> list[JobOutcome]:
    """Score the episodes of one campaign with one learner, in order (a lone session is a
    campaign of one); stops at the first job that fails (its outcome holds the error)."""
    outcomes: list[JobOutcome] = []
    learner: Learner | None = None
    for job in jobs:
        outcome, learner = run_job(job, learner)
        outcomes.append(outcome)
        if outcome.error:
            break
    return outcomes


def run_job(job: EvalJob, learner: Learner | None = None) -> tuple[JobOutcome, Learner | None]:
    """Score `job` (replay or closed-loop); PhriDataErrors come back as `JobOutcome.error`.
    ``learner``: the one the campaign's previous episode left (None: a fresh one); returns
    the learner for the next episode."""
    from phri_data.learners.factory import make_learner

    try:
        if job.mode == "closed-loop":
            (run, learner), study = _closed_loop(job, learner), None
        else:
            from phri_data.evaluators.replay import replay_learner

            if learner is None:
                learner = make_learner(job.learner, dict(job.learner_params))
            log = _study_log(job)
            replay = _replay_inputs(job, log)
            run = replay_learner(
                learner,
                replay.context,
                replay.observations,
                replay.theta_star,
                learner_rng(job),
                replay.scoring,
                job.feedback,
            )
            study = _study(job, run, log, replay)
    except PhriDataError as err:
        outcome = JobOutcome(
            session_id=job.session_id,
            learner=job.learner,
            error=f"session {job.session_id}, learner {job.learner}: {err}",
        )
        return outcome, None
    theta = None if run.theta is None else [[float(v) for v in row] for row in run.theta]
    outcome = JobOutcome(
        session_id=job.session_id,
        learner=job.learner,
        metrics=dict(run.metrics),
        t_s=[float(t) for t in run.t_s],
        theta=theta,
        study=study,
    )
    return outcome, learner


def _study_log(job: EvalJob) -> DecodedSession | None:
    """The imported session's MCAP (the study robot's weights and plans) when the replay needs
    it: to compare the study condition's learner with the study robot, or for a profile that
    follows the session's log. None otherwise."""
    if not (job.logged and job.mcap_path):
        return None
    from phri_data.learners.profiles import PROFILES
    from phri_data.store.mcapfile.decode import decode_session

    if job.learner != job.condition and not PROFILES.get(job.profile).follows_logs:
        return None

    return decode_session(Path(job.mcap_path))


@dataclass(frozen=True)
class ReplayInputs:
    """What a replay feeds the learner: the context (a study log's plans in force when the
    profile replays them), the context the scores plan with, the observations, θ* (F,)."""

    context: LearnerContext
    scoring: LearnerContext
    observations: list[Observation]
    theta_star: NDArray[np.float64]


def _study(
    job: EvalJob, run: ScoredRun, log: DecodedSession | None, replay: ReplayInputs
) -> dict[str, Any] | None:
    """The replay against the study robot's logged weights (None: not a study condition's
    learner on an imported session, or a learner without weights)."""
    if log is None or job.learner != job.condition or run.theta is None:
        return None
    from phri_data.evaluators.study_agreement import (
        agreement,
        forced_updates,
        study_weight_history,
    )
    from phri_data.learners.factory import make_learner
    from phri_data.tasks import TASKS

    study_t, study_theta = study_weight_history(log)
    if len(study_t) == 0 or study_theta.shape[1] != run.theta.shape[1]:
        return None
    forced = forced_updates(
        make_learner(job.learner, dict(job.learner_params)),
        replay.context,
        replay.observations,
        study_t,
        study_theta,
        learner_rng(job),
    )
    task = TASKS.get(job.task)
    return agreement(
        run.t_s,
        run.theta,
        study_t,
        study_theta,
        np.asarray(task.theta_min, dtype=np.float64),
        np.asarray(task.theta_max, dtype=np.float64),
        np.asarray(task.update_gain, dtype=np.float64),
        forced,
    )


def session_log(log: DecodedSession, steps: StepBlock) -> SessionLog:
    """The robot log of an imported session: its logged plans (kind "planned", time order),
    the times of its joint readings (steps rows without human torque: the tracked samples)
    and of its interaction samples (rows with one)."""
    from phri_data.learners.profiles import LoggedPlan, SessionLog
    from phri_data.planning.trajectory import Trajectory

    plans = tuple(
        LoggedPlan(
            p.t_ns / 1e9,
            Trajectory(
                np.asarray(p.waypoints_rad, dtype=np.float64),
                (np.asarray(p.waypoint_t_ns, dtype=np.float64) - p.waypoint_t_ns[0]) / 1e9,
            ),
        )
        for p in sorted(log.plans, key=lambda p: p.t_ns)
        if p.kind == "planned"
    )
    t_s = np.asarray(steps.t_ns, dtype=np.float64) / 1e9
    touched = np.any(np.asarray(steps.tau_human_Nm) != 0.0, axis=1)
    return SessionLog(plans=plans, angle_t_s=t_s[~touched], interaction_t_s=t_s[touched])


def _replay_inputs(job: EvalJob, log: DecodedSession | None) -> ReplayInputs:
    from phri_data.datasets.reader import parse_session_config
    from phri_data.errors import DatasetError
    from phri_data.learners.context import build_learner_context
    from phri_data.learners.observations import interaction_samples, logged_samples
    from phri_data.learners.profiles import PROFILES
    from phri_data.robot.kinematics import ArmKinematics
    from phri_data.robot.world import PHYSICS_DT_S
    from phri_data.store.tables import read_steps_table
    from phri_data.tasks import TASKS

    block_s = 0.1
    if job.config_json:
        block_s = parse_session_config(job.config_json, "config_json", job.session_id).block_s
    sid, steps = read_steps_table(Path(job.steps_path))
    if sid and sid != job.session_id:
        raise DatasetError(f"{job.steps_path}: holds session {sid!r}, not {job.session_id!r}")
    task = TASKS.get(job.task)
    kinematics = ArmKinematics()
    scoring = build_learner_context(task, kinematics, job.profile)
    context = scoring  # one context (one plan cache) unless the profile follows the log
    if log is not None and PROFILES.get(job.profile).follows_logs:
        context = build_learner_context(task, kinematics, job.profile, session_log(log, steps))
    if job.episode:
        context = dataclasses.replace(context, episode=job.episode)
    theta_star = np.asarray(
        task.theta_star if job.theta_star is None else job.theta_star, dtype=np.float64
    )
    if theta_star.shape != context.theta0.shape:
        raise DatasetError(
            f"session {job.session_id}: theta_star has {theta_star.size} weights, task "
            f"{job.task!r} has {context.theta0.size} features"
        )
    if job.logged:
        observations = logged_samples(steps)
    else:
        observations = interaction_samples(steps, round(block_s / PHYSICS_DT_S))
    return ReplayInputs(context, scoring, observations, theta_star)


def _closed_loop(job: EvalJob, learner: Learner | None) -> tuple[ScoredRun, Learner]:
    from phri_data.datasets.reader import parse_session_config
    from phri_data.evaluators.closed_loop import closed_loop_learner

    config = parse_session_config(job.config_json, "config_json", job.session_id)
    return closed_loop_learner(config, job.learner, job.learner_params, learner)


def learner_rng(job: EvalJob) -> np.random.Generator:
    """The online learner's generator of the job's session (see the module docstring)."""
    children = np.random.SeedSequence([job.seed, job.index]).spawn(LEARNER_RNG_CHILD + 1)
    return np.random.default_rng(children[LEARNER_RNG_CHILD])
