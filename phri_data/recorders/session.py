"""The simulated session loop (docs/simulation.md): MuJoCo physics, the arm's joint servo, human,
learner.

Timing. Physics runs at 1 kHz and is rolled out in C (`mujoco.rollout`) in blocks of
``block_s`` = 100 ms. Sample k of the 1 kHz streams, at t_k = k ms, is the state *before* physics
step k+1 together with what acts during that step: the servo command toward the plan at t_k
and the human wrench at t_k. The human reacts to the EE state at t_k − reaction_delay (≥ 100 ms,
so always already simulated). The sensed human torque is τ_H = J(q_k)ᵀ F_H,k + N(0, σ²).

Interaction samples. Like the studies' 10 Hz torque log, each block gives one interaction sample:
the block mean of τ_H with every component at or below the study threshold zeroed; it counts as
interaction when any survives (`phri_data.learners.observations.interaction_sample`). The
learner observes every interaction sample and may deform, update θ̂ and replan; the controller
switches to a new plan at the next block.

Nothing reads the wall clock: the same SessionConfig gives byte-identical outputs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from phri_data.faults import NO_FAULTS, Faults
from phri_data.learners import Learner
from phri_data.learners.observations import interaction_sample
from phri_data.learners.options import pending_advice
from phri_data.recorders.config import SessionConfig
from phri_data.recorders.setup import SessionSetup, build_session
from phri_data.recorders.sink import NullSink, SessionSink
from phri_data.recorders.summary import SessionTrace
from phri_data.robot.world import PHYSICS_DT_S
from phri_data.schema.records import StepBlock, concat_blocks

NS_PER_S = 1_000_000_000
STEP_NS = round(PHYSICS_DT_S * NS_PER_S)


@dataclass
class SessionRun:
    """Everything one session produced (what the tables and summary are computed from)."""

    setup: SessionSetup
    steps: list[StepBlock] = field(default_factory=list)
    trace: SessionTrace | None = None
    q_final: np.ndarray = field(default_factory=lambda: np.zeros(7))


def run_session(
    config: SessionConfig,
    mcap_path: Path | None,
    faults: Faults = NO_FAULTS,
    learner: Learner | None = None,
) -> SessionRun:
    """Simulate one session, writing its MCAP to `mcap_path` (None: write nothing, e.g. for a
    closed-loop evaluation); returns the in-memory record. ``faults``: `phri_data.faults`.
    ``learner``: the previous episode's (`build_session`); the run's is ``run.setup.learner``."""
    setup = build_session(config, learner)
    loop = _Loop(setup)
    if mcap_path is None:
        loop.run(NullSink())
    else:
        with setup.open_writer(mcap_path, faults) as writer:
            loop.run(writer)
    return SessionRun(setup=setup, steps=loop.steps, trace=loop.trace, q_final=loop.q_final)


class _Loop:
    def __init__(self, setup: SessionSetup) -> None:
        self.s = setup
        self.cfg = setup.config
        self.block = round(self.cfg.block_s / PHYSICS_DT_S)
        self.n_blocks = round(setup.duration_s / self.cfg.block_s)
        self.n_steps = self.n_blocks * self.block
        self.delay_steps = round(setup.human.params.reaction_delay_s / PHYSICS_DT_S)
        self.steps: list[StepBlock] = []
        self.q_final = np.zeros(7)
        self.trace = SessionTrace.empty(setup)
        self.hand_every = round(1000.0 / self.cfg.hand_rate_hz)
        world = setup.world
        self.gains = world.gains
        self.n_ctrl = world.model.nu
        nstate_spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state_spec = nstate_spec
        self.control_spec = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED
        self.n_body = world.model.nbody
        self.xfrc_cols = self.n_ctrl + 6 * world.ee_body_id + np.arange(6)
        # indices of qpos / qvel inside a FULLPHYSICS state vector: [time, qpos, qvel, ...]
        self.q_idx = 1 + world.qpos_adr
        self.qd_idx = 1 + world.model.nq + world.qvel_adr

    def run(self, writer: SessionSink) -> None:
        s, world, n, blk = self.s, self.s.world, self.n_steps, self.block
        model, data = world.model, world.data
        world.reset(s.start_q)
        # Whole-session state and sensor rows; row k = before physics step k+1 (row 0: start).
        # `mujoco.rollout` writes each block's rows in place.
        states = np.zeros((n + 1, mujoco.mj_stateSize(model, self.state_spec)))
        mujoco.mj_getState(model, data, states[0], self.state_spec)
        sens = np.zeros((n + 1, model.nsensordata))
        sens[0] = data.sensordata
        self.trace.record_plan(s.learner, 0, writer)
        control = np.zeros((1, blk, self.n_ctrl + 6 * self.n_body))
        flush_blocks = round(self.cfg.flush_every_s / self.cfg.block_s)
        unwritten = 0
        for b in range(self.n_blocks):
            k0, k1 = b * blk, (b + 1) * blk
            k = np.arange(k0, k1)
            t_s = k.astype(np.float64) * PHYSICS_DT_S
            q_des, qd_des = s.interpolate(s.learner.plan(), t_s)
            wrench = s.human.wrench(t_s, *_ee_states(sens, np.maximum(k - self.delay_steps, 0)))
            control[0, :, :7] = q_des
            control[0, :, 7:14] = self.gains.velocity_control(qd_des)
            control[0][:, self.xfrc_cols] = wrench
            rollout.rollout(
                model,
                data,
                states[k0],
                control,
                control_spec=self.control_spec,
                state=states[k0 + 1 : k1 + 1].reshape(1, blk, -1),
                sensordata=sens[k0 + 1 : k1 + 1].reshape(1, blk, -1),
            )
            q, qd = states[k0:k1, self.q_idx], states[k0:k1, self.qd_idx]
            step = StepBlock(
                t_ns=k.astype(np.int64) * STEP_NS,
                q_rad=q,
                qd_rad_s=qd,
                tau_cmd_Nm=self.gains.torque(q_des, qd_des, q, qd),
                ee_pos_world_m=sens[k0:k1, :3],
                ee_quat_world_xyzw=sens[k0:k1, _XYZW],
                wrench_ee_N=wrench,
                tau_human_Nm=s.sense_torque(q, wrench),
            )
            self.steps.append(step)
            self._interaction_sample(
                writer,
                k1 * PHYSICS_DT_S,
                states[k1, self.q_idx],
                states[k1, self.qd_idx],
                sens[k1, :3],
                step.tau_human_Nm,
                wrench,
            )
            if (b + 1) % flush_blocks == 0 or b + 1 == self.n_blocks:
                # samples reach the file once per flushed second: fewer, larger encoder calls
                second = concat_blocks(self.steps[unwritten:])
                unwritten = len(self.steps)
                writer.write_steps(second)
                hand = s.hand_block(second, self.hand_every)  # mocap never feeds back: batch it
                if hand is not None:
                    writer.write_hand(hand)
                writer.flush()
        self.q_final = states[n, self.q_idx]
        self.trace.finish(writer, self.q_final, int(n * STEP_NS))

    def _interaction_sample(
        self,
        writer: SessionSink,
        t_s: float,
        q: np.ndarray,
        qd: np.ndarray,
        ee_pos: np.ndarray,
        tau_h: np.ndarray,
        wrench: np.ndarray,
    ) -> None:
        obs = interaction_sample(t_s, q, qd, ee_pos, tau_h, wrench)
        learner = self.s.learner
        version = learner.plan_version_
        theta_before = None if learner.theta_ is None else learner.theta_.copy()
        learner.observe(obs)
        learner.act(obs)  # RL learners choose their action here; plan-followers return None
        for advice in pending_advice(learner, t_s):  # an option learner's adviser
            writer.write_advice(advice)
        t_ns = round(t_s * NS_PER_S)
        self.trace.record_sample(writer, obs, t_ns, theta_before)
        if learner.plan_version_ != version:
            self.trace.record_plan(learner, t_ns, writer)


_XYZW = np.array([4, 5, 6, 3])
"""Columns of the EE quaternion as xyzw in a sensordata row ([pos (3), quat wxyz (4)])."""


def _ee_states(sens: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, ...]:
    """EE position (N, 3), quaternion xyzw (N, 4), velocity (N, 3) and angular velocity (N, 3)
    at sensordata rows (N,), velocities by backward differences (zero at row 0)."""
    prev = np.maximum(rows - 1, 0)
    pos, quat = sens[rows, :3], sens[rows][:, _XYZW]
    vel = (pos - sens[prev, :3]) / PHYSICS_DT_S
    angvel = _angular_velocity(sens[prev][:, _XYZW], quat, PHYSICS_DT_S)
    return pos, quat, vel, angvel


def _angular_velocity(q0: np.ndarray, q1: np.ndarray, dt: float) -> np.ndarray:
    """World-frame angular velocity (N, 3) rad/s between xyzw quaternions q0 → q1 (N, 4)."""
    # ω ≈ 2 vec(q1 ⊗ q0⁻¹) / dt, sign-corrected to the short way round
    x0, y0, z0, w0 = -q0[:, 0], -q0[:, 1], -q0[:, 2], q0[:, 3]
    x1, y1, z1, w1 = q1[:, 0], q1[:, 1], q1[:, 2], q1[:, 3]
    vx = w1 * x0 + x1 * w0 + y1 * z0 - z1 * y0
    vy = w1 * y0 - x1 * z0 + y1 * w0 + z1 * x0
    vz = w1 * z0 + x1 * y0 - y1 * x0 + z1 * w0
    w = w1 * w0 - x1 * x0 - y1 * y0 - z1 * z0
    sign = np.where(w < 0, -1.0, 1.0)
    out: np.ndarray = 2.0 * sign[:, None] * np.stack([vx, vy, vz], axis=1) / dt
    return out
