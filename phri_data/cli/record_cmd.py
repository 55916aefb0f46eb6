"""`phri record`: simulate sessions into a dataset."""

from __future__ import annotations

import math
from pathlib import Path

import typer

from phri_data.errors import ConfigError
from phri_data.executors import MAX_JOBS
from phri_data.recorders.limits import BLOCK_S, MAX_DURATION_S, MAX_EPISODES, MAX_SESSIONS

HELP = """Simulate pHRI sessions (MuJoCo arm, simulated human, online learner) into a dataset.

Writes sessions/<id>.mcap (open with `rerun FILE.mcap`), tables/*.parquet and dataset.json.

Example:

  phri record --task cup --learner map --human rational --sessions 10 --seed 0 --out runs/cup-map

  phri record --task transport --learner gp-q --combine action-biasing --sessions 5 --out runs/tr

  phri record --task cup --learner map --profile corl2017 --sessions 10 --out runs/cup-study

  phri record --task cup --learner none --arm impedance --sessions 10 --out runs/cup-stiff

  phri record --task cup --learner map --human-params runs/cal/human_params.json --out runs/cup

  phri record --task reach --learner gp-q --episodes 10 --sessions 5 --out runs/reach-curve

  phri record --task tabletop --learner mcts --learner-param feedback_probability=1 --out runs/tt

  phri record --task cup --learner rrc --protocol corrections+comparisons:3 --out runs/cup-rrc

  phri record --task laptop --learner map --protocol corrections+estop --out runs/laptop-estop

  RAY_ADDRESS=10.0.0.5:6379 phri record --task cup --sessions 1000 --executor ray --out /shared/cup
"""


def parse_human_params(pairs: list[str], flag: str = "--human-param") -> dict[str, float]:
    """``["max_force_N=30", ...]`` -> ``{"max_force_N": 30.0}``; bad pairs raise ConfigError
    naming `flag`."""
    out: dict[str, float] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ConfigError(f"{flag} {pair!r}: expected KEY=VALUE")
        try:
            number = float(value)
        except ValueError:
            raise ConfigError(f"{flag} {key}={value!r}: not a number") from None
        if not math.isfinite(number):
            raise ConfigError(f"{flag} {key}={value}: value must be finite")
        out[key] = number
    return out


def parse_teacher_params(pairs: list[str]) -> dict[str, float]:
    """``["beta_comparison=2"]`` -> ``{"beta_comparison": 2.0}``; bad pairs raise ConfigError."""
    return parse_human_params(pairs, flag="--teacher-param")


def parse_learner_params(pairs: list[str], combine: str = "") -> dict[str, str]:
    """``["mu=0.004"]`` (+ ``--combine``) -> ``{"mu": "0.004"}``; the learner validates values."""
    out: dict[str, str] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key or not value:
            raise ConfigError(f"--learner-param {pair!r}: expected KEY=VALUE")
        out[key] = value
    if combine:
        out["combine"] = combine
    return out


def record(
    task: str = typer.Option(..., help="Task name (phri list tasks)."),
    learner: str = typer.Option("none", help="Learner name (phri list learners)."),
    human: str = typer.Option("", help="Simulated human (phri list humans); default rational."),
    human_params: Path | None = typer.Option(
        None,
        help="A human-parameter file (phri calibrate's human_params.json): its model and "
        "values; --human-param overrides single values on top.",
    ),
    sessions: int = typer.Option(
        1, help=f"Number of sessions (simulated participants), 1 ≤ N ≤ {MAX_SESSIONS:,}."
    ),
    seed: int = typer.Option(
        0, help="Base seed, 0 ≤ S ≤ 2**63 - 1; session i uses SeedSequence((seed, i))."
    ),
    out: Path = typer.Option(..., help="Output dataset directory (must be empty or new)."),
    jobs: int = typer.Option(
        1, help=f"Sessions run in parallel in a local process pool, 1 ≤ J ≤ {MAX_JOBS}."
    ),
    executor: str = typer.Option(
        "process", help="process (local pool of --jobs) or ray (RAY_ADDRESS, else a local Ray)."
    ),
    duration: float = typer.Option(
        0.0,
        help=f"Simulated seconds per session (0: the task's own, 15 s), 0.5 ≤ D ≤ "
        f"{MAX_DURATION_S:g} in whole {BLOCK_S} s blocks (memory: ~1 MB per simulated second).",
    ),
    human_param: list[str] = typer.Option(
        [],
        help="Override a human parameter, KEY=VALUE (repeatable), finite and within its "
        "range, e.g. max_force_N=30 (0 < F ≤ 500 N); the error names the range.",
    ),
    learner_param: list[str] = typer.Option(
        [],
        help="Learner setting, KEY=VALUE (repeatable), finite and within its range, e.g. "
        "mu=0.004 for map (0 < mu ≤ 0.1 rad/(N·m)); the error names the range.",
    ),
    combine: str = typer.Option(
        "",
        help="gp-q / hierarchical: reward-shaping, q-augmentation, action-biasing or "
        "control-sharing (Knox & Stone).",
    ),
    profile: str = typer.Option(
        "",
        help="Learner profile of the deforming learners (phri list profiles): a study robot's "
        "planner and update rules, corl2017 or hri2018, or dense (every waypoint free, "
        "replanned from the measured state). Default: the task's study robot (corl2017 for "
        "cup/table/laptop/human, hri2018 for cup-table/hri-table), dense for other tasks.",
    ),
    arm: str = typer.Option(
        "",
        help="Simulated arm: jaco-admittance (the studies' Jaco in admittance mode with its "
        "velocity PID, fitted to the CoRL 2017 logs) or impedance (a stiff joint impedance). "
        "Default: jaco-admittance for the study tasks, impedance for other tasks.",
    ),
    episodes: int = typer.Option(
        1,
        help=f"Episodes per session, 1 ≤ K ≤ {MAX_EPISODES}: each session becomes a campaign of "
        "K episodes with the same participant, the learner keeping what it learnt (one MCAP "
        "per episode, ids <session>-e000 …).",
    ),
    protocol: str = typer.Option(
        "corrections",
        help="Session protocol, parts joined by '+': corrections (the person pushes during the "
        "task), comparisons:N (N queries after it), estop (pressed when the end effector "
        "enters the task's keep-out zone; estop:boltzmann: a Boltzmann-chosen stop time), "
        "demonstration[:S] (the person guides the arm for the whole task or its first S s). "
        "E.g. corrections+comparisons:3, comparisons:5, corrections+estop, "
        "corrections+demonstration:5.",
    ),
    teacher_param: list[str] = typer.Option(
        [],
        help="Override a simulated-teacher parameter of a feedback protocol, KEY=VALUE "
        "(repeatable), finite and within its range, e.g. beta_comparison=2 (0 ≤ β ≤ 1e6 per "
        "cost unit); the error names the range.",
    ),
    same_participant: bool = typer.Option(
        False, help="Do not vary the human's parameters between sessions."
    ),
    overwrite: bool = typer.Option(False, help="Replace an existing dataset at --out."),
    quiet: bool = typer.Option(False, help="No progress bar."),
) -> None:
    from phri_data.api import record as record_sessions
    from phri_data.api import record_config
    from phri_data.cli.progress import progress_bar
    from phri_data.executors import make_executor

    if not math.isfinite(duration) or duration < 0:
        raise ConfigError(f"--duration must be a finite number >= 0, got {duration}")
    params = parse_learner_params(learner_param, combine)
    config = record_config(
        task,
        learner=learner,
        human=human,
        human_params=human_params,
        human_overrides=parse_human_params(human_param),
        learner_params=params,
        sessions=sessions,
        seed=seed,
        duration_s=duration or None,
        vary_participants=not same_participant,
        profile=profile,
        arm=arm,
        episodes=episodes,
        protocol=protocol,
        teacher_params=parse_teacher_params(teacher_param),
    )
    make_executor(executor, jobs)  # a bad --executor / --jobs fails before the progress bar
    with progress_bar(f"recording {task}/{learner}", enabled=not quiet) as callback:
        result = record_sessions(
            config, out, jobs=jobs, executor=executor, overwrite=overwrite, progress=callback
        )
    typer.echo(f"wrote {len(result.session_ids)} sessions to {result.out_dir}")
