"""Feedback beyond physical corrections: comparisons, demonstrations and e-stops (format 2.1.0).

The reward-rational choice view (Jeon, Milli & Dragan, "Reward-rational (implicit) choice: a
unifying formalism for reward learning", NeurIPS 2020) treats every kind of human feedback as a
choice c from a set C, grounded in trajectories; a physical correction (an `Observation` with
``interacting``) is one kind, and these records are the others. Each is one row of its own
table (``tables/comparisons.parquet``, ``demonstrations.parquet``, ``estops.parquet``) and one
message on its own MCAP topic (``/human/comparison``, ``/human/demonstration``,
``/human/estop``; docs/format.md).

Conventions as in `phri_data.schema.records`: times are int64 ns of session time, joint angles
rad in URDF convention, positions m in the world frame, feature vectors Φ (F,) in the task's
feature order and in cost form (the robot's cost is θᵀΦ; the person's reward −θ*ᵀΦ).
``index`` counts the records of one kind within a session, from 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

from phri_data.schema.records import F64, I64, _shape

QUERY_KINDS: Final = ("random", "active")
"""How a comparison's pair was chosen: at random from the candidates, or by expected
information gain / volume removal (`ComparisonRecord.query`)."""

ESTOP_REASONS: Final = ("keep-out", "boltzmann")
"""Why a simulated person stopped the robot: its end effector entered the task's keep-out zone,
or a Boltzmann-rational choice of the stopping time (`EStopRecord.reason`)."""


@dataclass(frozen=True)
class ComparisonRecord:
    """One comparison query: two trajectories shown, the one the person preferred.

    t_ns: when the pair was shown; response_time_ns: from showing to the answer (> 0);
    query: one of `QUERY_KINDS`; chosen: 0 (path A) or 1 (path B).
    waypoints_a_rad / waypoints_b_rad (W, 7) and waypoint_t_a_ns / waypoint_t_b_ns (W,): the
    two trajectories as the robot would run them (the W of A and B may differ);
    ee_path_a_world_m / ee_path_b_world_m (W, 3): their end-effector positions (for the
    viewer); phi_a / phi_b (F,): their features, cost form.
    """

    index: int
    t_ns: int
    response_time_ns: int
    query: str
    chosen: int
    waypoints_a_rad: F64 = field(metadata=_shape(None, 7))
    waypoint_t_a_ns: I64 = field(metadata=_shape(None))
    ee_path_a_world_m: F64 = field(metadata=_shape(None, 3))
    phi_a: F64 = field(metadata=_shape(None))
    waypoints_b_rad: F64 = field(metadata=_shape(None, 7))
    waypoint_t_b_ns: I64 = field(metadata=_shape(None))
    ee_path_b_world_m: F64 = field(metadata=_shape(None, 3))
    phi_b: F64 = field(metadata=_shape(None))


@dataclass(frozen=True)
class DemonstrationRecord:
    """One kinesthetic demonstration: the person guided the compliant robot along a segment.

    t_start_ns / t_end_ns: the segment's session times; waypoints_rad (W, 7) and
    waypoint_t_ns (W,): the guided joint path, sampled at the robot's waypoint rate;
    ee_path_world_m (W, 3): its end-effector positions; phi (F,): features of the demonstrated
    trajectory, cost form.
    """

    index: int
    t_start_ns: int
    t_end_ns: int
    waypoints_rad: F64 = field(metadata=_shape(None, 7))
    waypoint_t_ns: I64 = field(metadata=_shape(None))
    ee_path_world_m: F64 = field(metadata=_shape(None, 3))
    phi: F64 = field(metadata=_shape(None))


@dataclass(frozen=True)
class EStopRecord:
    """One e-stop: the person stopped the robot at t_ns; it then holds still.

    reason: one of `ESTOP_REASONS`; q_rad (7,) and ee_pos_world_m (3,): the robot's state at
    the stop. The trajectory up to the stop is the session's own (its steps and /joint_states).
    """

    index: int
    t_ns: int
    reason: str
    q_rad: F64 = field(metadata=_shape(7))
    ee_pos_world_m: F64 = field(metadata=_shape(3))


Feedback = ComparisonRecord | DemonstrationRecord | EStopRecord
"""A feedback record other than a physical correction."""

FEEDBACK_KINDS: Final = ("correction", "comparison", "demonstration", "estop")
"""Every kind of feedback, in the order reports list them (corrections are `Observation`s)."""


def feedback_kind(record: Feedback) -> str:
    """The `FEEDBACK_KINDS` name of a record."""
    if isinstance(record, ComparisonRecord):
        return "comparison"
    if isinstance(record, DemonstrationRecord):
        return "demonstration"
    return "estop"


def feedback_time_ns(record: Feedback) -> int:
    """When a record's feedback reached the robot (ns): a comparison's answer, a
    demonstration's end, an e-stop's press."""
    if isinstance(record, ComparisonRecord):
        return record.t_ns + record.response_time_ns
    if isinstance(record, DemonstrationRecord):
        return record.t_end_ns
    return record.t_ns


def feedback_order(record: Feedback) -> tuple[int, int, int]:
    """Sort key of a session's records: when the feedback reached the robot
    (`feedback_time_ns`, ns), then the `FEEDBACK_KINDS` order, then the record's ``index``."""
    return (feedback_time_ns(record), FEEDBACK_KINDS.index(feedback_kind(record)), record.index)
