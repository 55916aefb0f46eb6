"""Session protocols: which kinds of feedback the simulated person gives, and when.

A protocol is named by a short spec, parts joined by ``+`` (`parse_protocol`):

* ``corrections`` — the person pushes the robot during the task (the session's `HumanModel`);
  a protocol without it keeps their hands off the arm (`HandsOff`: the wrench is exactly 0);
* ``comparisons:N`` — after the task, at its end t_end, N comparison queries (1 ≤ N ≤
  `MAX_QUERIES`; ``comparisons`` alone is 1), each shown when the previous one is answered
  (its time + response time);
* ``estop`` or ``estop:keep-out`` — the person presses the e-stop
  `TeacherParams.estop_reaction_s` after the end effector, checked at every interaction sample
  (10 Hz), enters the task's keep-out zone (`phri_data.tasks.zones`: a region of space, or
  for the cup task a tilt past which the cup spills); ``estop:boltzmann`` —
  at t = 0 they choose the stopping time from the initial plan by `FeedbackTeacher.choose_stop`
  over its waypoint times (grounding: the plan up to the waypoint, and the rest of the task at
  the mean rate of their own plan, `phri_data.humans.stopping`; the last waypoint is "no
  stop"), and press at that time. After a stop the robot holds its
  configuration at the press for the rest of the session and the person lets go;
* ``demonstration`` or ``demonstration:S`` — the person guides the arm along a near-optimal
  path for the whole task, or its first S seconds (whole waypoint intervals), then lets the
  robot go on under the learner's plan (`phri_data.recorders.kinesthetic`); no e-stop is
  watched while they guide.

The default, ``corrections``, is the toolkit's behaviour before protocols existed: its
sessions are those recorded before, byte for byte but for the ``format_version`` metadata
(2.1.0). Feedback protocols need an objective
task (the study tasks: comparisons plan whole tasks under other weights).

Comparison pairs come from the learner when it is a `FeedbackLearner`
(``propose_comparison(t_s, rng)``); otherwise each pair is the plans of two weight vectors
drawn uniformly from the learners' weight box [θ_min, θ_max] of the context (which holds θ0),
query kind "random". Every answer is a `ComparisonRecord` written through the sink, appended
to `SessionRun.feedback` and given to a `FeedbackLearner` (``observe_feedback``); an e-stop
and a demonstration likewise as an `EStopRecord` / `DemonstrationRecord`. A new plan or θ̂
that feedback causes is logged at the feedback's time (after the task: at the answer's time).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Final

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import RecorderError
from phri_data.humans.stopping import stop_choices
from phri_data.learners.base import FeedbackLearner, Observation
from phri_data.planning.trajectory import Trajectory
from phri_data.recorders.kinesthetic import KinestheticDemonstration
from phri_data.recorders.protocol_spec import (
    DEFAULT_PROTOCOL,
    ESTOP_MODES,
    MAX_QUERIES,
    ProtocolSpec,
    check_protocol_task,
    parse_protocol,
)
from phri_data.recorders.sink import write_feedback
from phri_data.schema.feedback import QUERY_KINDS, ComparisonRecord, EStopRecord, Feedback
from phri_data.tasks.zones import keepout_zone

if TYPE_CHECKING:
    from phri_data.recorders.setup import SessionSetup
    from phri_data.recorders.sink import SessionSink

__all__ = [
    "DEFAULT_PROTOCOL",
    "ESTOP_MODES",
    "MAX_QUERIES",
    "ProtocolSpec",
    "SessionFeedback",
    "check_protocol_task",
    "parse_protocol",
]

Array = NDArray[np.float64]
NS_PER_S: Final = 1_000_000_000
ReplanHook = Callable[[int], None]
"""Called with the time (ns) at which feedback after the task gave the learner a new plan."""


class SessionFeedback:
    """The protocol of one running session: its e-stop watch, the comparisons after the task,
    and the records they produced (`records`, time order). ``hold_q`` (7,) rad is the
    configuration the robot holds after an e-stop (None before)."""

    def __init__(self, setup: SessionSetup) -> None:
        self.setup = setup
        self.spec = setup.protocol
        self.records: list[Feedback] = []
        self.hold_q: Array | None = None
        learner = setup.learner
        self.learner = learner if isinstance(learner, FeedbackLearner) else None
        self._zone = keepout_zone(setup.task.name) if self.spec.estop == "keep-out" else None
        self._entered_s: float | None = None
        self.demonstration = (
            KinestheticDemonstration(setup, self.spec.demonstration_s)
            if self.spec.demonstration_s
            else None
        )
        self._stop_at_s = self._boltzmann_stop() if self.spec.estop == "boltzmann" else None

    def guided(self, t_s: float) -> Trajectory | None:
        """The path the person leads the arm along at session time t_s (a demonstration's
        segment), None when the robot follows its plan."""
        demo = self.demonstration
        return demo.guided if demo is not None and demo.active(t_s) else None

    def hands_off(self, t_s: float) -> bool:
        """Whether the session's human model is kept from pushing at t_s (s): after an e-stop
        the person has let go, during a demonstration they guide instead."""
        return self.hold_q is not None or self.guided(t_s) is not None

    def _emit(self, writer: SessionSink, rec: Feedback) -> None:
        write_feedback(writer, rec)
        self.records.append(rec)
        if self.learner is not None:
            self.learner.observe_feedback(rec)

    def after_sample(self, writer: SessionSink, obs: Observation) -> None:
        """At an interaction sample (after the learner observed it): the demonstration's
        progress and the e-stop watch (not while the person guides the arm)."""
        if self.demonstration is not None:
            demonstrated = self.demonstration.sample(obs)
            if demonstrated is not None:
                self._emit(writer, demonstrated)
            if self.demonstration.active(obs.t_s):
                return
        if self.hold_q is not None or not self.spec.estop:
            return
        t = obs.t_s
        if self._zone is not None:
            if self._entered_s is None:
                rot = self.setup.kinematics.ee_pose(obs.q_rad)[1]
                if self._zone.entered(obs.ee_pos_world_m, rot):
                    self._entered_s = t
            due = self._entered_s is not None and (
                t >= self._entered_s + self.setup.teacher.params.estop_reaction_s - 1e-9
            )
        else:
            due = self._stop_at_s is not None and t >= self._stop_at_s - 1e-9
        if due:
            self.hold_q = np.array(obs.q_rad, dtype=np.float64)
            rec = EStopRecord(
                index=0,
                t_ns=round(t * NS_PER_S),
                reason=self.spec.estop,
                q_rad=self.hold_q.copy(),
                ee_pos_world_m=np.array(obs.ee_pos_world_m, dtype=np.float64),
            )
            self._emit(writer, rec)

    def _boltzmann_stop(self) -> float | None:
        """The chosen stopping time (s) among the initial plan's waypoint times after 0, None
        for "no stop" (its last); the rest of the task priced by the person's own plan."""
        s = self.setup
        plan = s.learner.plan()
        choices = stop_choices(s.context.features, plan.t_s, plan.t_s, plan.waypoints_rad, 0.0)
        i = s.teacher.choose_stop(choices, s.context.features(s.optimal.waypoints_rad))
        return None if i == len(choices.times_s) - 1 else float(choices.times_s[i])

    def after_task(self, writer: SessionSink, t_end_ns: int, on_replan: ReplanHook) -> None:
        """The comparison queries after the task: the first shown at t_end_ns, each next one
        when the previous is answered. ``on_replan(t_ns)`` logs a plan the answers changed."""
        t_ns = t_end_ns
        for index in range(self.spec.comparisons):
            version = self.setup.learner.plan_version_
            rec = self._comparison(index, t_ns)
            self._emit(writer, rec)
            t_ns = rec.t_ns + rec.response_time_ns
            if self.setup.learner.plan_version_ != version:
                on_replan(t_ns)

    def _comparison(self, index: int, t_ns: int) -> ComparisonRecord:
        s = self.setup
        t_s = t_ns / NS_PER_S
        if self.learner is not None:
            a, b, query = self.learner.propose_comparison(t_s, s.query_rng)
            if query not in QUERY_KINDS:
                raise RecorderError(
                    f"learner {s.config.learner!r}: query kind {query!r} is not one of "
                    f"{', '.join(QUERY_KINDS)}"
                )
        else:
            a, b, query = self._random_plan(), self._random_plan(), "random"
        phi_a = s.context.features(a.waypoints_rad)
        phi_b = s.context.features(b.waypoints_rad)
        chosen, response_s = s.teacher.compare(phi_a, phi_b)
        return ComparisonRecord(
            index=index,
            t_ns=t_ns,
            response_time_ns=max(round(response_s * NS_PER_S), 1),
            query=query,
            chosen=chosen,
            waypoints_a_rad=a.waypoints_rad,
            waypoint_t_a_ns=_times_ns(a),
            ee_path_a_world_m=s.kinematics.ee_positions(a.waypoints_rad),
            phi_a=phi_a,
            waypoints_b_rad=b.waypoints_rad,
            waypoint_t_b_ns=_times_ns(b),
            ee_path_b_world_m=s.kinematics.ee_positions(b.waypoints_rad),
            phi_b=phi_b,
        )

    def _random_plan(self) -> Trajectory:
        """The whole-task plan of weights drawn uniformly from [θ_min, θ_max]."""
        ctx = self.setup.context
        theta = self.setup.query_rng.uniform(ctx.theta_min, ctx.theta_max)
        return ctx.plan(np.asarray(theta, dtype=np.float64), None, 0.0)


def _times_ns(traj: Trajectory) -> NDArray[np.int64]:
    out: NDArray[np.int64] = np.round(traj.t_s * NS_PER_S).astype(np.int64)
    return out
