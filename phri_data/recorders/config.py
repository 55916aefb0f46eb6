"""Validated recording configuration: what `phri record` asks for, resolved per session.

Seeding: session ``i`` of a run with base seed ``s`` uses
``numpy.random.SeedSequence([s, i])``; its children drive the simulated human, the sensor noise,
the hand measurement and the learner independently. The learner is not part of the seed, so
recording ``--learner none`` and ``--learner map`` with the same seed meets the same simulated
participants with the same noise: the comparison is paired.

Campaigns: with ``episodes = K > 1`` session ``i`` becomes a campaign of K episodes with the same
participant (drawn from ``SeedSequence([s, i])`` as a lone session's) and one learner object
whose learnt state carries over; episode ``e > 0`` draws its noise from
``SeedSequence([s, i, e])`` (episode 0 is the lone session's draw).

Protocols (`phri_data.recorders.protocol`): a session whose protocol asks for comparisons,
demonstrations or e-stops draws them from two more streams, the children of
``SeedSequence(entropy, spawn_key=(4,))`` (the fifth child of the session's sequence, entropy
``[s, i]`` or ``[s, i, e]``): the queries' (the learner's proposals or the random pairs) and
the teacher's answers. The four streams above are untouched, so the same participant meets
every protocol.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any

from phri_data.errors import ConfigError, HumanModelError
from phri_data.recorders.limits import BLOCK_S, MAX_DURATION_S, MAX_EPISODES, MAX_SEED, MAX_SESSIONS
from phri_data.recorders.protocol_spec import (
    DEFAULT_PROTOCOL,
    ProtocolSpec,
    check_protocol_task,
    parse_protocol,
)
from phri_data.robot.arms import ARMS, DEFAULT_ARM, STUDY_ARM


@dataclass(frozen=True)
class SessionConfig:
    """Everything that determines one simulated session (re-simulates it exactly)."""

    session_id: str
    index: int
    task: str
    learner: str
    human: str
    seed: int
    duration_s: float | None = None
    vary_participants: bool = True
    human_overrides: tuple[tuple[str, float], ...] = ()
    learner_params: tuple[tuple[str, str], ...] = ()
    profile: str = "dense"
    """Learner profile of the session's context (`phri_data.learners.profiles`); configs
    written before format 1.2.0 have none and were recorded under ``dense``."""
    arm: str = DEFAULT_ARM
    """The simulated arm (`phri_data.robot.arms.ARMS`); configs written before format 1.4.0
    have none and were recorded with the ``impedance`` arm."""
    block_s: float = BLOCK_S
    hand_rate_hz: float = 100.0
    tf_rate_hz: float = 100.0
    flush_every_s: float = 1.0
    sensor_noise_Nm: float = 0.05
    campaign_id: str = ""
    """The campaign this session is an episode of ("": a lone session; configs written before
    format 1.5.0 have none)."""
    episode: int = 0
    """The episode's number in its campaign (0 for a lone session)."""
    protocol: str = DEFAULT_PROTOCOL
    """The session protocol's spec (`phri_data.recorders.protocol`); configs written before
    format 2.1.0 have none and were recorded under ``corrections``."""
    teacher_params: tuple[tuple[str, float], ...] = ()
    """`TeacherParams` overrides of a feedback protocol (the resolved parameters are in the
    session metadata, ``teacher_params``)."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (the MCAP config attachment)."""
        out = asdict(self)
        out["human_overrides"] = dict(self.human_overrides)
        out["learner_params"] = dict(self.learner_params)
        out["teacher_params"] = dict(self.teacher_params)
        if not self.campaign_id:  # a lone session's config reads as before format 1.5.0
            del out["campaign_id"], out["episode"]
        if self.protocol == DEFAULT_PROTOCOL and not self.teacher_params:
            del out["protocol"], out["teacher_params"]  # reads as before format 2.1.0
        return out


@dataclass(frozen=True)
class RecordConfig:
    """A recording run: `sessions` sessions of one task × learner × human model."""

    task: str
    learner: str
    human: str
    sessions: int = 1
    seed: int = 0
    duration_s: float | None = None
    vary_participants: bool = True
    human_overrides: dict[str, float] = field(default_factory=dict)
    learner_params: dict[str, str] = field(default_factory=dict)
    profile: str = ""
    """Learner profile; "" = the task's study robot's (`simulation_profile`)."""
    arm: str = ""
    """Simulated arm; "" = the task's study robot's (`simulation_arm`)."""
    episodes: int = 1
    """Episodes per campaign (1: lone sessions); see the module docstring."""
    protocol: str = DEFAULT_PROTOCOL
    """Session protocol spec (`phri_data.recorders.protocol`), stored canonical."""
    teacher_params: dict[str, float] = field(default_factory=dict)
    """`TeacherParams` overrides (a feedback protocol only)."""

    def __post_init__(self) -> None:
        check_count("sessions", self.sessions, 1, MAX_SESSIONS)
        check_count("episodes", self.episodes, 1, MAX_EPISODES)
        check_count("seed", self.seed, 0, MAX_SEED)
        if self.duration_s is not None:
            check_duration("duration", self.duration_s)
        for key, value in self.human_overrides.items():
            if not math.isfinite(value):
                raise ConfigError(f"--human-param {key}={value}: value must be finite")
        from phri_data.learners.profiles import PROFILES

        if self.profile and self.profile not in PROFILES.names():
            valid = ", ".join(PROFILES.names())
            raise ConfigError(f"--profile {self.profile!r}: choose one of {valid}")
        if self.arm and self.arm not in ARMS:
            raise ConfigError(f"--arm {self.arm!r}: choose one of {', '.join(ARMS)}")
        spec = parse_protocol(self.protocol)
        object.__setattr__(self, "protocol", spec.name)
        check_teacher_params(spec, self.teacher_params)
        if not spec.is_default:
            from phri_data.tasks import TASKS

            check_protocol_task(spec, TASKS.get(self.task), self.duration_s)

    def session_configs(self) -> list[SessionConfig]:
        """One SessionConfig per session (per episode of each campaign), in recording order."""
        from phri_data.learners.profiles import simulation_profile
        from phri_data.tasks import TASKS

        overrides = tuple(sorted(self.human_overrides.items()))
        task = TASKS.get(self.task)
        teacher = tuple(sorted(self.teacher_params.items()))
        profile = self.profile or simulation_profile(task)
        arm = self.arm or simulation_arm(task)
        ids = [
            session_id(self.task, self.learner, self.human, self.seed, i, self.protocol)
            for i in range(self.sessions)
        ]
        return [
            SessionConfig(
                session_id=episode_id(ids[i], e, self.episodes),
                index=i,
                task=self.task,
                learner=self.learner,
                human=self.human,
                seed=self.seed,
                duration_s=self.duration_s,
                vary_participants=self.vary_participants,
                human_overrides=overrides,
                learner_params=tuple(sorted(self.learner_params.items())),
                profile=profile,
                arm=arm,
                campaign_id=ids[i] if self.episodes > 1 else "",
                episode=e,
                protocol=self.protocol,
                teacher_params=teacher,
            )
            for i in range(self.sessions)
            for e in range(self.episodes)
        ]


def check_teacher_params(spec: ProtocolSpec, overrides: dict[str, float]) -> None:
    """Raise `ConfigError` for teacher parameters that are unknown or out of range, or given
    to a protocol without comparisons, demonstrations or e-stops."""
    if not overrides:
        return
    if spec.comparisons == 0 and not spec.estop and not spec.demonstration_s:
        raise ConfigError(
            f"--teacher-param: protocol {spec.name!r} asks for no comparison, demonstration "
            "or e-stop"
        )
    from phri_data.humans.teacher import teacher_params

    try:
        teacher_params(overrides)
    except HumanModelError as err:
        raise ConfigError(f"--teacher-param: {err}") from None


def simulation_arm(task: object) -> str:
    """The arm a simulated session of `task` uses unless one is chosen: the studies' Jaco
    (`STUDY_ARM`) for a task with a ``study``, else `DEFAULT_ARM`."""
    return STUDY_ARM if getattr(task, "study", None) else DEFAULT_ARM


def session_config_from_dict(data: dict[str, Any]) -> SessionConfig:
    """Inverse of `SessionConfig.to_dict` (e.g. from sessions.parquet ``config_json``)."""
    values = dict(data)
    values["human_overrides"] = tuple(sorted(dict(values.get("human_overrides", {})).items()))
    values["learner_params"] = tuple(sorted(dict(values.get("learner_params", {})).items()))
    values["teacher_params"] = tuple(sorted(dict(values.get("teacher_params", {})).items()))
    try:
        return SessionConfig(**values)
    except TypeError as err:
        raise ConfigError(f"session config has unexpected fields: {err}") from err


def simulated_participant(config: SessionConfig) -> str:
    """The simulated person a session meets (sessions.parquet ``participant``).

    ``<human>-s<seed>-p<index>`` when participants vary: the sessions of one seed and index meet
    the same person whatever the learner (a paired design); ``<human>`` when they do not. With
    human overrides, ``-<8 hex digits of their sha256>`` follows the human's name (other
    parameters make another person)."""
    name = config.human
    if config.human_overrides:
        text = json.dumps(dict(config.human_overrides), sort_keys=True)
        name += "-" + hashlib.sha256(text.encode()).hexdigest()[:8]
    if not config.vary_participants:
        return name
    return f"{name}-s{config.seed}-p{config.index:04d}"


def session_id(
    task: str, learner: str, human: str, seed: int, index: int, protocol: str = DEFAULT_PROTOCOL
) -> str:
    """Stable, file-name-safe session id, e.g. ``cup-map-rational-s0-0003``; a session under
    another protocol than the default has its canonical spec after the learner, ``+`` written
    ``_`` and ``:`` dropped, e.g. ``cup-rrc-corrections_comparisons3-rational-s0-0003`` (so the
    protocols of one learner can share a dataset)."""
    if protocol != DEFAULT_PROTOCOL:
        learner = f"{learner}-{protocol.replace('+', '_').replace(':', '')}"
    return f"{task}-{learner}-{human}-s{seed}-{index:04d}"


def episode_id(campaign: str, episode: int, episodes: int) -> str:
    """The session id of an episode: ``<campaign>-e<episode, 3 digits>`` in a campaign of
    several episodes, the campaign's own id for a lone session."""
    return campaign if episodes == 1 else f"{campaign}-e{episode:03d}"


def campaigns(sessions: list[SessionConfig]) -> list[list[SessionConfig]]:
    """Sessions grouped into campaigns in order (a lone session is a campaign of one)."""
    out: list[list[SessionConfig]] = []
    for cfg in sessions:
        if cfg.campaign_id and out and out[-1][0].campaign_id == cfg.campaign_id:
            out[-1].append(cfg)
        else:
            out.append([cfg])
    return out


def check_count(name: str, value: int, low: int, high: int) -> None:
    """Raise ConfigError unless low <= value <= high."""
    if not low <= value <= high:
        raise ConfigError(f"--{name} must be between {low} and {high}, got {value}")


def check_duration(name: str, value: float) -> None:
    """Raise ConfigError unless 0 < value <= MAX_DURATION_S and value is whole BLOCK_S blocks."""
    ok = 0 < value <= MAX_DURATION_S  # False for NaN
    blocks = value / BLOCK_S if ok else 0.0
    if not (ok and round(blocks) >= 1 and abs(blocks - round(blocks)) < 1e-6):
        raise ConfigError(
            f"--{name} must be a multiple of {BLOCK_S} s in (0, {MAX_DURATION_S:g}] s, got {value}"
        )
