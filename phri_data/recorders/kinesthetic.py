"""Kinesthetic demonstrations: the person guides the compliant arm along their preferred path
for a segment [0, S) of the task (protocol ``demonstration[:S]``, `phri_data.recorders.protocol`).

What the person demonstrates. Candidates are the θ*-optimal whole-task plan restricted to the
segment's waypoints (W, 7) rad and ``n_demo_candidates − 1`` deformations of it,
ξ_k = ξ* + sin²(π t / S) δ_k with δ_k ~ N(0, ``demo_deform_rad``²) per joint (7,): each starts
at the task's start configuration and ends on the optimal path at S. The teacher picks one
Boltzmann-rationally, P(k) ∝ exp(−β_d θ*ᵀΦ(ξ_k)) (`FeedbackTeacher.choose_demonstration`),
so demonstrations are near-optimal with noise β_d sets (Jeon, Milli & Dragan, NeurIPS 2020:
demonstrations as a choice among trajectories). The deformations and the choice are drawn
from the teacher's generator when the session starts.

How the robot follows. The arm is in teach mode: during the segment its servo reference is the
chosen path (the person's guiding hand is modelled kinematically: the arm goes where it is
led; no guiding wrench is simulated, so the wrench and sensed human torque carry only the
sensor noise) and the session's human model does not push. The demonstration record holds the
*executed* path: the measured joint angles at the segment's waypoint times. At S the record
is written, handed to a feedback learner, and the robot continues under the learner's plan.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from phri_data.learners.base import Observation
from phri_data.planning.trajectory import Trajectory
from phri_data.schema.feedback import DemonstrationRecord

if TYPE_CHECKING:
    from phri_data.recorders.setup import SessionSetup

Array = NDArray[np.float64]
NS_PER_S = 1_000_000_000


class KinestheticDemonstration:
    """One demonstrated segment of a session (module docstring). ``guided``: the path the
    person leads the arm along, (W, 7) rad at the segment's waypoint times (s)."""

    def __init__(self, setup: SessionSetup, segment_s: float) -> None:
        optimal = setup.optimal
        session_s = min(setup.duration_s, setup.task.duration_s)
        end_s = min(segment_s, session_s)
        if end_s == session_s:
            end_s = float(optimal.t_s[optimal.t_s <= session_s + 1e-9][-1])
        keep = optimal.t_s <= end_s + 1e-9
        xi_star, t_s = optimal.waypoints_rad[keep], optimal.t_s[keep]
        teacher = setup.teacher
        p = teacher.params
        bump = np.sin(np.pi * (t_s - t_s[0]) / (t_s[-1] - t_s[0])) ** 2
        deltas = teacher.rng.normal(0.0, p.demo_deform_rad, (p.n_demo_candidates - 1, 7))
        candidates = [xi_star, *(xi_star + bump[:, None] * d for d in deltas)]
        phis = np.array([setup.context.features(c) for c in candidates])
        chosen = teacher.choose_demonstration(phis)
        self.setup = setup
        self.guided = Trajectory(candidates[chosen], t_s)
        self.end_s = float(t_s[-1])
        self._executed: dict[int, Array] = {0: np.asarray(setup.start_q, dtype=np.float64)}
        self.done = False

    def active(self, t_s: float) -> bool:
        """Whether the person still guides the arm at session time t_s (s)."""
        return not self.done and t_s < self.end_s - 1e-9

    def sample(self, obs: Observation) -> DemonstrationRecord | None:
        """Keep the measured joint angles at a waypoint time; the record once the segment ends
        (None before and after)."""
        if self.done:
            return None
        t = self.guided.t_s
        i = int(np.argmin(np.abs(t - obs.t_s)))
        if abs(t[i] - obs.t_s) < 1e-9:
            self._executed[i] = np.array(obs.q_rad, dtype=np.float64)
        if obs.t_s < self.end_s - 1e-9:
            return None
        self.done = True
        q = np.array([self._executed.get(i, self.guided.waypoints_rad[i]) for i in range(len(t))])
        return DemonstrationRecord(
            index=0,
            t_start_ns=round(float(t[0]) * NS_PER_S),
            t_end_ns=round(self.end_s * NS_PER_S),
            waypoints_rad=q,
            waypoint_t_ns=np.round(t * NS_PER_S).astype(np.int64),
            ee_path_world_m=self.setup.kinematics.ee_positions(q),
            phi=self.setup.context.features(q),
        )
