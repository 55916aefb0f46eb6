"""Everything a simulated session needs, built from its `SessionConfig`.

`build_session` resolves the registries (task, human, learner), seeds the independent random
streams, plans the human's preferred (θ*-optimal) trajectory and wires the learner context.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

import phri_data
from phri_data.errors import ConfigError, RecorderError
from phri_data.faults import NO_FAULTS, Faults
from phri_data.humans import HUMANS, HandMotion, HandPredictor, HumanModel, in_contact
from phri_data.humans.adviser import HandsOff
from phri_data.humans.params import sample_participant
from phri_data.humans.path import PreferredPath
from phri_data.humans.teacher import FeedbackTeacher, teacher_params
from phri_data.learners import Learner, LearnerContext
from phri_data.learners.context import build_learner_context
from phri_data.learners.factory import make_learner
from phri_data.planning.interpolation import WaypointInterpolator
from phri_data.planning.trajectory import Trajectory
from phri_data.recorders.config import SessionConfig, check_duration
from phri_data.recorders.mcap_writer import SessionMcapWriter
from phri_data.recorders.protocol_spec import ProtocolSpec, check_protocol_task, parse_protocol
from phri_data.robot.arms import arm_gains
from phri_data.robot.description import JOINT_NAMES, urdf_text
from phri_data.robot.kinematics import ArmKinematics
from phri_data.robot.world import PHYSICS_DT_S, ArmWorld
from phri_data.schema.records import FORMAT_VERSION, HandBlock, StepBlock
from phri_data.tasks import TASKS, Task
from phri_data.tasks.features import PoseCost
from phri_data.tasks.zones import keepout_zone

Array = NDArray[np.float64]
PREFERRED_PATH_RATE_HZ = 20.0
"""Sampling of the human's preferred EE path (linear between samples: chords of ~5 mm)."""
FEEDBACK_STREAM = 4
"""Spawn key of the protocol's random streams (`phri_data.recorders.config`)."""


@dataclass
class SessionSetup:
    """The resolved parts of one session (see module docstring)."""

    config: SessionConfig
    task: Task
    kinematics: ArmKinematics
    world: ArmWorld
    human: HumanModel
    learner: Learner
    context: LearnerContext
    optimal: Trajectory
    duration_s: float
    sensor_rng: np.random.Generator
    hand: HandMotion
    predictor: HandPredictor
    protocol: ProtocolSpec
    teacher: FeedbackTeacher
    """The person answering the protocol's comparisons and pressing its e-stop."""
    query_rng: np.random.Generator
    """Draws of the protocol's queries (a learner's proposals, random pairs)."""

    @property
    def start_q(self) -> Array:
        return np.asarray(self.task.start_q_rad, dtype=np.float64)

    def interpolator(self, plan: Trajectory) -> WaypointInterpolator:
        """The joint reference of `plan` (the spline of its waypoints)."""
        return WaypointInterpolator(plan.waypoints_rad, plan.t_s)

    def sensor_noise(self, n: int) -> Array:
        """The torque sensor's noise N(0, σ²) (n, 7) N·m of a whole session's n samples (drawn
        in sample order from the sensor stream: the same numbers block by block)."""
        out: Array = self.sensor_rng.normal(0.0, self.config.sensor_noise_Nm, size=(n, 7))
        return out

    def add_human_torque(self, tau: Array, q: Array, wrench: Array) -> None:
        """τ_H = J(q)ᵀ F_H + noise in place: `tau` (N, 7) N·m holds the noise rows (from
        `sensor_noise`); q (N, 7) rad, wrench (N, 6) of the same samples."""
        contact = np.flatnonzero(np.any(wrench != 0.0, axis=1))
        if contact.size:
            jac = self.kinematics.ee_poses_and_jacobians(q[contact])[2]
            tau[contact] += np.einsum("nij,ni->nj", jac, wrench[contact])

    def hand_block(self, step: StepBlock, every: int) -> HandBlock | None:
        """Hand motion, noisy mocap and Kalman prediction at the samples with k % every == 0."""
        rows = np.flatnonzero((step.t_ns // round(PHYSICS_DT_S * 1e9)) % every == 0)
        if rows.size == 0:
            return None
        t_ns = step.t_ns[rows]
        contact = in_contact(step.wrench_ee_N[rows])
        p_true = self.hand.positions(t_ns / 1e9, step.ee_pos_world_m[rows], contact)
        z = self.hand.measure(p_true)
        if self.predictor.last_t_ns_ is None:
            self.predictor.reset(z[0])
        return self.predictor.process(t_ns, z, p_true)

    def metadata(self) -> dict[str, str]:
        """Session facts for the MCAP Metadata record (strings only)."""
        cfg = self.config
        facts: dict[str, Any] = {
            "session_id": cfg.session_id,
            "index": cfg.index,
            "seed": cfg.seed,
            "task": cfg.task,
            "learner": cfg.learner,
            "human": cfg.human,
            "human_params": self.human.params_dict(),
            "feature_names": list(self.task.feature_names),
            "theta0": list(self.task.theta0),
            "theta_star": list(self.task.theta_star),
            "duration_s": self.duration_s,
            "format_version": FORMAT_VERSION,
            "phri_data_version": phri_data.__version__,
            "mujoco_version": mujoco.__version__,
            "source": "simulation",
        }
        if not self.protocol.is_default:  # default sessions keep their metadata bytes
            facts["protocol"] = self.protocol.name
            facts["teacher_params"] = self.teacher.params.to_dict()
            zone = keepout_zone(cfg.task) if self.protocol.estop == "keep-out" else None
            if zone is not None:
                facts["keepout_zone"] = zone.to_dict()
        return {
            k: v if isinstance(v, str) else json.dumps(v, sort_keys=True)
            for k, v in sorted(facts.items())
        }

    @contextmanager
    def open_writer(self, path: Path, faults: Faults = NO_FAULTS) -> Iterator[SessionMcapWriter]:
        """An open MCAP writer for this session, closed (with summary) on success."""
        writer = SessionMcapWriter(
            path,
            urdf=urdf_text(),
            joint_names=JOINT_NAMES,
            joint_origins=self.kinematics.joint_origins,
            metadata=self.metadata(),
            config_json=json.dumps(self.config.to_dict(), sort_keys=True).encode(),
            tf_decimation=round(1000.0 / self.config.tf_rate_hz),
            kinematics=self.kinematics,
            faults=faults,
        )
        writer.open()
        try:
            yield writer
        except BaseException:
            writer.abandon()  # left as a crashed recording: `phri dataset repair` recovers it
            raise
        writer.close()


def build_session(config: SessionConfig, learner: Learner | None = None) -> SessionSetup:
    """Resolve registries, seed the random streams and plan the human's preferred path.

    ``learner``: the previous episode's learner of the campaign (``config.episode > 0``), whose
    learnt state carries over; None builds a fresh one from the registry."""
    task = TASKS.get(config.task)
    check_session_duration(config, task)
    protocol = parse_protocol(config.protocol)
    check_protocol_task(protocol, task, config.duration_s)
    if learner is None:
        learner = make_learner(config.learner, dict(config.learner_params))
    if not learner.applies_to(task.kind):
        raise RecorderError(
            f"learner {config.learner!r} does not apply to {task.kind} task {config.task!r}"
        )
    base = np.random.SeedSequence([config.seed, config.index]).spawn(4)
    participant_rng = np.random.default_rng(base[0])
    streams = base
    if config.episode:  # the same participant, the episode's own noise
        streams = np.random.SeedSequence([config.seed, config.index, config.episode]).spawn(4)
    rngs = [np.random.default_rng(s) for s in streams]
    if config.episode == 0:  # a lone session's human draws its person and its noise in turn
        rngs[0] = participant_rng
    human_rng, sensor_rng, hand_rng, learner_rng = rngs
    human = HUMANS.get(config.human)(**dict(config.human_overrides))
    if config.vary_participants:
        params = sample_participant(human.params, participant_rng)
        human = HUMANS.get(config.human)(**params.to_dict())
    if task.kind == "sequential" or not protocol.corrections:  # hands off the arm
        human = HandsOff(human)
    kinematics = ArmKinematics()
    context = build_learner_context(task, kinematics, config.profile)
    if config.episode:
        context = dataclasses.replace(context, episode=config.episode)
    optimal = context.plan(np.asarray(task.theta_star, dtype=np.float64), None, 0.0)
    human.reset(human_preferred_path(task, kinematics, optimal), human_rng)
    learner.reset(context, learner_rng)
    hand = HandMotion()
    hand.reset(hand_rng)
    duration = config.duration_s if config.duration_s is not None else task.duration_s
    entropy = [config.seed, config.index] + ([config.episode] if config.episode else [])
    query_seq, teacher_seq = np.random.SeedSequence(entropy, spawn_key=(FEEDBACK_STREAM,)).spawn(2)
    teacher = FeedbackTeacher(
        np.asarray(task.theta_star, dtype=np.float64),
        teacher_params(dict(config.teacher_params)),
        np.random.default_rng(teacher_seq),
    )
    return SessionSetup(
        config=config,
        task=task,
        kinematics=kinematics,
        world=ArmWorld(gains=arm_gains(config.arm)),
        human=human,
        learner=learner,
        context=context,
        optimal=optimal,
        duration_s=duration,
        sensor_rng=sensor_rng,
        hand=hand,
        predictor=HandPredictor(dt_s=1.0 / config.hand_rate_hz),
        protocol=protocol,
        teacher=teacher,
        query_rng=np.random.default_rng(query_seq),
    )


def check_session_duration(config: SessionConfig, task: Task) -> None:
    """A session lasts whole 100 ms blocks, at most `MAX_DURATION_S`, and at least one of the
    task's waypoint intervals (the task cost needs two executed waypoints)."""
    if config.duration_s is None:
        return
    check_duration("duration", config.duration_s)
    if config.duration_s < task.waypoint_dt_s:
        raise ConfigError(
            f"--duration {config.duration_s} s: task {task.name!r} needs at least "
            f"{task.waypoint_dt_s} s (two of its waypoints, for the task cost)"
        )


def human_preferred_path(
    task: Task, kinematics: ArmKinematics, optimal: Trajectory
) -> PreferredPath:
    """What the simulated human wants: the θ*-optimal path (objective tasks), or for
    collaborative tasks the hand trajectory it leads with (`task.hand_reference`), at the
    start orientation of the EE; for sequential tasks the EE path of the θ*-optimal option
    sequence (`phri_data.learners.options.context`)."""
    if task.kind == "sequential":
        return preferred_path(kinematics, optimal)
    if task.kind != "collaborative":
        cost = PoseCost(tuple(task.feature_names), tuple(map(float, task.theta_star)))
        return preferred_path(kinematics, optimal, cost)
    t = np.arange(0.0, task.duration_s + 1e-9, 1.0 / PREFERRED_PATH_RATE_HZ)
    pos, _ = task.hand_reference(t)  # type: ignore[attr-defined]
    _, rot = kinematics.ee_pose(np.asarray(task.start_q_rad, dtype=np.float64))
    quat = np.tile(Rotation.from_matrix(rot).as_quat(), (len(t), 1))
    return PreferredPath(t_s=t, p_world_m=np.asarray(pos), quat_world_xyzw=quat)


def preferred_path(
    kinematics: ArmKinematics, trajectory: Trajectory, pose_cost: PoseCost | None = None
) -> PreferredPath:
    """The EE path (100 Hz samples) of a joint trajectory, as the human's preferred path, with
    the person's objective of a pose (`PreferredPath.pose_cost`)."""
    t = np.arange(trajectory.t_s[0], trajectory.t_s[-1] + 1e-9, 1.0 / PREFERRED_PATH_RATE_HZ)
    q, _ = WaypointInterpolator(trajectory.waypoints_rad, trajectory.t_s)(t)
    pos, rot = kinematics.ee_poses(q)
    quat = Rotation.from_matrix(rot).as_quat()
    return PreferredPath(t_s=t, p_world_m=pos, quat_world_xyzw=quat, pose_cost=pose_cost)
