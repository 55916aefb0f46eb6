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

Feedback protocols (`phri_data.recorders.protocol`, `SessionFeedback`): after each interaction
sample the protocol watches for the e-stop; once pressed, the plan reference is the stop
configuration held still and the person lets go (zero wrench). While the person demonstrates
(kinesthetic teaching) the reference is the path they guide the arm along. Comparison queries
follow the task's end.

Nothing reads the wall clock: the same SessionConfig gives byte-identical outputs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from phri_data.faults import NO_FAULTS, Faults
from phri_data.learners import Learner
from phri_data.learners.observations import interaction_sample
from phri_data.learners.options import pending_advice
from phri_data.planning.interpolation import SampledReference
from phri_data.planning.trajectory import Trajectory
from phri_data.recorders.config import SessionConfig
from phri_data.recorders.protocol import SessionFeedback
from phri_data.recorders.setup import SessionSetup, build_session
from phri_data.recorders.sink import NullSink, SessionSink
from phri_data.recorders.summary import SessionTrace
from phri_data.robot.world import PHYSICS_DT_S
from phri_data.schema.feedback import Feedback
from phri_data.schema.records import StepBlock

NS_PER_S = 1_000_000_000
STEP_NS = round(PHYSICS_DT_S * NS_PER_S)
REFERENCE_WINDOW = 16_384
"""Largest window (samples, ~16 s) of the plan reference evaluated at once (`SampledReference`)."""


@dataclass
class SessionRun:
    """Everything one session produced (what the tables and summary are computed from).

    ``steps`` holds the session's 1 kHz samples as one `StepBlock` (a list, as every consumer
    takes consecutive blocks)."""

    setup: SessionSetup
    steps: list[StepBlock] = field(default_factory=list)
    trace: SessionTrace | None = None
    q_final: np.ndarray = field(default_factory=lambda: np.zeros(7))
    mcap_sha256: str = ""
    """Hex sha256 of the MCAP written (hashed as written); empty when none was."""
    feedback: list[Feedback] = field(default_factory=list)
    """The session's comparisons, demonstrations and e-stops, in time order (its protocol's)."""


def run_session(
    config: SessionConfig,
    mcap_path: Path | None,
    faults: Faults = NO_FAULTS,
    learner: Learner | None = None,
    before_close: Callable[[SessionRun], None] | None = None,
) -> SessionRun:
    """Simulate one session, writing its MCAP to `mcap_path` (None: write nothing, e.g. for a
    closed-loop evaluation; the hand stream, which only the MCAP holds, is then not simulated);
    returns the in-memory record. ``faults``: `phri_data.faults`. ``learner``: the previous
    episode's (`build_session`); the run's is ``run.setup.learner``. ``before_close`` is called
    with the run (no ``mcap_sha256`` yet) once the loop is done, before the MCAP's final chunk,
    summary and fsync (e.g. to start encoding the steps table meanwhile); it must write
    nothing."""
    setup = build_session(config, learner)
    loop = _Loop(setup)
    if mcap_path is None:
        loop.run(NullSink(), with_hand=False)
        run = _run_of(setup, loop)
        if before_close is not None:
            before_close(run)
        return run
    with setup.open_writer(mcap_path, faults) as writer:
        loop.run(writer, with_hand=True)
        run = _run_of(setup, loop)
        if before_close is not None:
            before_close(run)
    run.mcap_sha256 = writer.sha256
    return run


def _run_of(setup: SessionSetup, loop: _Loop) -> SessionRun:
    return SessionRun(
        setup=setup,
        steps=loop.steps,
        trace=loop.trace,
        q_final=loop.q_final,
        feedback=loop.feedback.records,
    )


class _Loop:
    """One session's loop. Per 100 ms block only what feeds back runs: the plan reference (a
    `SampledReference` window), the human, one rollout, the sensed torque and the learner's
    interaction sample; the 1 kHz records are assembled once per flushed second from
    whole-session arrays (row k = sample k), and the session's steps are views of them."""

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
        self.state_spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.control_spec = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED)
        self.n_body = world.model.nbody
        self.xfrc_cols = _columns(self.n_ctrl + 6 * world.ee_body_id + np.arange(6))
        # indices of qpos / qvel inside a FULLPHYSICS state vector: [time, qpos, qvel, ...]
        self.q_idx = _columns(1 + world.qpos_adr)
        self.qd_idx = _columns(1 + world.model.nq + world.qvel_adr)
        self._reference: tuple[Trajectory, SampledReference] | None = None
        self.feedback = SessionFeedback(setup)

    def _plan_rows(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
        """q_d, qd_d (k1 − k0, 7) of the plan in force at samples k0 … k1 − 1 (after an
        e-stop: the stop configuration, at rest)."""
        hold = self.feedback.hold_q
        if hold is not None:
            return np.tile(hold, (k1 - k0, 1)), np.zeros((k1 - k0, 7))
        guided = self.feedback.guided(k0 * PHYSICS_DT_S)
        plan = self.s.learner.plan() if guided is None else guided
        if self._reference is None or self._reference[0] is not plan:
            spline = self.s.interpolator(plan)
            # windows of 1, 2, 4 … blocks up to REFERENCE_WINDOW samples: a plan kept for long
            # is evaluated in a few calls, one replaced at the next block costs one block's
            ref = SampledReference(
                spline, PHYSICS_DT_S, self.n_steps, self.block, max(self.block, REFERENCE_WINDOW)
            )
            self._reference = (plan, ref)
        return self._reference[1].rows(k0, k1)

    def run(self, writer: SessionSink, with_hand: bool = True) -> None:
        s, world, n, blk = self.s, self.s.world, self.n_steps, self.block
        model, data = world.model, world.data
        world.reset(s.start_q)
        # Whole-session state and sensor rows; row k = before physics step k+1 (row 0: start).
        # The rollout writes each block's rows in place.
        states = np.zeros((n + 1, mujoco.mj_stateSize(model, self.state_spec)))
        mujoco.mj_getState(model, data, states[0], self.state_spec)
        sens = np.zeros((n + 1, model.nsensordata))
        sens[0] = data.sensordata
        ee = _EeRows(sens)
        # the 1 kHz columns of the steps, row k = sample k
        t_ns = np.arange(n, dtype=np.int64) * STEP_NS
        t_s = np.arange(n, dtype=np.int64).astype(np.float64) * PHYSICS_DT_S
        q_des, qd_des = np.empty((n, 7)), np.empty((n, 7))
        wrench, tau_h = np.empty((n, 6)), s.sensor_noise(n)
        q, qd, tau_cmd = np.empty((n, 7)), np.empty((n, 7)), np.empty((n, 7))
        self.trace.record_plan(s.learner, 0, writer)
        control = np.zeros((1, blk, self.n_ctrl + 6 * self.n_body))
        ctrl = control[0]
        feedforward = np.asarray(self.gains.velocity_feedforward)
        flush_blocks = round(self.cfg.flush_every_s / self.cfg.block_s)
        f0 = 0  # first sample not yet written
        with rollout.Rollout(nthread=0) as physics:
            for b in range(self.n_blocks):
                k0, k1 = b * blk, (b + 1) * blk
                qd_b, qdd_b = self._plan_rows(k0, k1)
                q_des[k0:k1], qd_des[k0:k1] = qd_b, qdd_b
                if self.feedback.hands_off(t_s[k0]):
                    w = np.zeros((blk, 6))
                else:
                    w = s.human.wrench(t_s[k0:k1], *ee.delayed(k0, k1, self.delay_steps))
                wrench[k0:k1] = w
                ctrl[:, :7] = qd_b
                np.multiply(feedforward, qdd_b, out=ctrl[:, 7:14])  # gains.velocity_control
                ctrl[:, self.xfrc_cols] = w
                physics.rollout(
                    [model],
                    [data],
                    states[k0 : k0 + 1],
                    control,
                    control_spec=self.control_spec,
                    skip_checks=True,
                    nstep=blk,
                    state=states[None, k0 + 1 : k1 + 1],
                    sensordata=sens[None, k0 + 1 : k1 + 1],
                )
                ee.simulated(k1)
                if w.any():
                    s.add_human_torque(tau_h[k0:k1], states[k0:k1, self.q_idx], w)
                self._interaction_sample(
                    writer,
                    k1 * PHYSICS_DT_S,
                    states[k1, self.q_idx].copy(),
                    states[k1, self.qd_idx].copy(),
                    sens[k1, :3],
                    tau_h[k0:k1],
                    w,
                )
                if (b + 1) % flush_blocks == 0 or b + 1 == self.n_blocks:
                    ee.derived(k1 - 1)
                    # samples reach the file once per flushed second: fewer, larger calls
                    q[f0:k1], qd[f0:k1] = states[f0:k1, self.q_idx], states[f0:k1, self.qd_idx]
                    tau_cmd[f0:k1] = self.gains.torque(
                        q_des[f0:k1], qd_des[f0:k1], q[f0:k1], qd[f0:k1]
                    )
                    rows = slice(f0, k1)
                    second = StepBlock(
                        t_ns=t_ns[rows],
                        q_rad=q[rows],
                        qd_rad_s=qd[rows],
                        tau_cmd_Nm=tau_cmd[rows],
                        ee_pos_world_m=ee.pos[rows],
                        ee_quat_world_xyzw=ee.quat[rows],
                        wrench_ee_N=wrench[rows],
                        tau_human_Nm=tau_h[rows],
                    )
                    f0 = k1
                    self._write_second(writer, second, with_hand)
        ee.derived(n - 1)
        whole = slice(0, n)
        self.steps = [
            StepBlock(
                t_ns=t_ns,
                q_rad=q,
                qd_rad_s=qd,
                tau_cmd_Nm=tau_cmd,
                ee_pos_world_m=ee.pos[whole],
                ee_quat_world_xyzw=ee.quat[whole],
                wrench_ee_N=wrench,
                tau_human_Nm=tau_h,
            )
        ]
        self.q_final = states[n, self.q_idx].copy()
        self.trace.finish(writer, self.q_final, int(n * STEP_NS))
        learner = s.learner
        self.feedback.after_task(
            writer, int(n * STEP_NS), lambda t: self.trace.record_plan(learner, t, writer)
        )

    def _write_second(self, writer: SessionSink, second: StepBlock, with_hand: bool) -> None:
        """A flushed second's samples, its hand stream (mocap never feeds back: batched), the
        flush."""
        writer.write_steps(second)
        if with_hand:
            hand = self.s.hand_block(second, self.hand_every)
            if hand is not None:
                writer.write_hand(hand)
        writer.flush()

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
        self.feedback.after_sample(writer, obs)
        if learner.plan_version_ != version:
            self.trace.record_plan(learner, t_ns, writer)


_XYZW = np.array([4, 5, 6, 3])
"""Columns of the EE quaternion as xyzw in a sensordata row ([pos (3), quat wxyz (4)])."""


class _EeRows:
    """The EE streams of the simulated sensordata rows (N + 1, 7) [pos (3), quat wxyz (4)]:
    position (view), quaternion xyzw, and velocity / angular velocity by backward differences
    (row 0: against itself). The derived streams are filled for every simulated row when a
    read needs a row not filled yet: once per block, or once per two blocks when the human's
    delay is two blocks or more."""

    def __init__(self, sens: np.ndarray) -> None:
        m = sens.shape[0]
        self.sens, self.pos = sens, sens[:, :3]
        self.quat, self.vel, self.angvel = np.empty((m, 4)), np.zeros((m, 3)), np.zeros((m, 3))
        self.quat[0] = sens[0, _XYZW]
        self.angvel[:1] = _angular_velocity(self.quat[:1], self.quat[:1], PHYSICS_DT_S)  # ~1e-14
        self._done = 1  # rows below are filled
        self._simulated = 1  # rows below are simulated

    def simulated(self, upto: int) -> None:
        """Rows up to and including `upto` are simulated."""
        self._simulated = upto + 1

    def derived(self, upto: int) -> None:
        """Fill the derived streams of every simulated row if row `upto` is not filled yet."""
        if upto < self._done:
            return
        a, b = self._done, self._simulated
        sens, quat = self.sens, self.quat
        quat[a:b, :3], quat[a:b, 3] = sens[a:b, 4:7], sens[a:b, 3]  # wxyz -> xyzw
        self.vel[a:b] = (self.pos[a:b] - self.pos[a - 1 : b - 1]) / PHYSICS_DT_S
        self.angvel[a:b] = _angular_velocity(quat[a - 1 : b - 1], quat[a:b], PHYSICS_DT_S)
        self._done = b

    def delayed(self, k0: int, k1: int, delay: int) -> tuple[np.ndarray, ...]:
        """Position (N, 3), quaternion xyzw (N, 4), velocity (N, 3) and angular velocity (N, 3)
        at rows max(k − delay, 0), k = k0 … k1 − 1 (already simulated: delay ≥ k1 − k0)."""
        lo = k0 - delay
        self.derived(k1 - 1 - delay)
        rows: slice | np.ndarray = (
            slice(lo, k1 - delay) if lo >= 0 else np.maximum(np.arange(lo, k1 - delay), 0)
        )
        return self.pos[rows], self.quat[rows], self.vel[rows], self.angvel[rows]


def _columns(index: np.ndarray) -> slice | np.ndarray:
    """``index`` as a slice when it is a run of consecutive columns (cheaper to apply)."""
    i = np.asarray(index)
    if i.ndim == 1 and i.size and np.array_equal(i, np.arange(i[0], i[0] + i.size)):
        return slice(int(i[0]), int(i[0]) + i.size)
    return i


# q1 ⊗ conj(q0) as 4 products per component (vx, vy, vz, w), summed in this order:
# term t of component c is q1[_Q1[t, c]] · q0[_Q0[t, c]] · _SIGN[t, c]
_Q1 = np.array([[3, 3, 3, 3], [0, 0, 0, 0], [1, 1, 1, 1], [2, 2, 2, 2]]).reshape(-1)
_Q0 = np.array([[0, 1, 2, 3], [3, 2, 1, 0], [2, 3, 0, 1], [1, 0, 3, 2]]).reshape(-1)
_SIGN = np.array(
    [[-1.0, -1.0, -1.0, 1.0], [1.0, 1.0, -1.0, 1.0], [-1.0, 1.0, 1.0, 1.0], [1.0, -1.0, 1.0, 1.0]]
).reshape(-1)


def _angular_velocity(q0: np.ndarray, q1: np.ndarray, dt: float) -> np.ndarray:
    """World-frame angular velocity (N, 3) rad/s between xyzw quaternions q0 → q1 (N, 4)."""
    # ω ≈ 2 vec(q1 ⊗ q0⁻¹) / dt, sign-corrected to the short way round; the products are
    # those of the component-wise formula (vx = w1 x0 + x1 w0 + y1 z0 − z1 y0, … with
    # x0 = −q0x …) and are summed in its order, so the result is the same to the bit
    terms = (q1[:, _Q1] * (q0[:, _Q0] * _SIGN)).reshape(-1, 4, 4)
    v = terms[:, 0] + terms[:, 1]
    v += terms[:, 2]
    v += terms[:, 3]
    sign = np.where(v[:, 3] < 0, -1.0, 1.0)
    out: np.ndarray = 2.0 * sign[:, None] * v[:, :3] / dt
    return out
