"""Record types of a session: the one schema source for MCAP topics and Arrow tables.

Every record is a frozen dataclass of numpy arrays (or scalars). Field names carry units and
frames; array shapes are given per field. Timestamps are int64 nanoseconds of *simulated* time
since the session start (never wall clock), so the same seed gives byte-identical files.

Frames: ``world`` is the robot base frame (z up). Quaternions are (x, y, z, w).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field, fields
from functools import cache
from typing import Any, Final, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import SchemaError

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

FORMAT_VERSION: Final = "2.1.0"
"""Semver of the on-disk dataset format (docs/format.md). 1.1.0: ``dataset.json`` may hold
``provenance`` (package versions, `phri_data.provenance`); 1.2.0: a session config may hold
``profile`` (the learner profile; absent: ``dense``); 1.3.0: ``sessions.parquet`` has the
``participant``, ``study``, ``condition`` and ``attempt`` columns, and an interaction sample's
torque is cleaned as the study robot cleaned it (`phri_data.learners.observations`); 1.4.0: a
session config may hold ``arm`` (the simulated arm, `phri_data.robot.arms.ARMS`; absent:
``impedance``); 1.5.0: campaigns (``campaign_id``, ``episode``) and ``/human/advice``; 2.0.0:
``dataset.json`` is a small head naming the file table ``tables/files.parquet`` (the session and
file lists moved there; 1.x datasets are still read and `phri dataset repair` migrates them);
2.1.0: feedback records (`phri_data.schema.feedback`): the topics ``/human/comparison``,
``/human/demonstration``, ``/human/estop`` and the tables ``comparisons``, ``demonstrations``,
``estops``, each present only in a session or dataset with feedback of its kind."""

EVENT_KINDS: Final = ("correction_start", "correction_end", "replan", "goal_reached", "session_end")

SHAPE_KEY: Final = "shape"
"""Dataclass-field metadata key of an array field's shape (the Arrow schemas are derived from it).

In the *Block records the shape excludes the leading sample axis (it is the per-row shape);
in the one-row records it is the whole shape. ``None`` marks a variable-length axis.
"""


def _shape(*dims: int | None) -> dict[str, tuple[int | None, ...]]:
    return {SHAPE_KEY: dims}


@dataclass(frozen=True)
class StepBlock:
    """N consecutive 1 kHz physics samples (one block of the session loop).

    Fields (N = number of samples):
      t_ns (N,) int64; q_rad, qd_rad_s, tau_cmd_Nm, tau_human_Nm (N, 7);
      ee_pos_world_m (N, 3); ee_quat_world_xyzw (N, 4);
      wrench_ee_N (N, 6) = [force_x, force_y, force_z (N), torque_x, torque_y, torque_z (N·m)],
      applied by the human at the EE (link 7 origin), world axes.
    ``tau_cmd_Nm`` is the impedance controller's torque; ``tau_human_Nm`` the sensed human
    joint torque J^T F + sensor noise.
    """

    t_ns: I64 = field(metadata=_shape())
    q_rad: F64 = field(metadata=_shape(7))
    qd_rad_s: F64 = field(metadata=_shape(7))
    tau_cmd_Nm: F64 = field(metadata=_shape(7))
    ee_pos_world_m: F64 = field(metadata=_shape(3))
    ee_quat_world_xyzw: F64 = field(metadata=_shape(4))
    wrench_ee_N: F64 = field(metadata=_shape(6))
    tau_human_Nm: F64 = field(metadata=_shape(7))

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


@dataclass(frozen=True)
class HandBlock:
    """K hand samples at the motion-capture rate (e.g. 100 Hz).

    t_ns (K,); p_hand_true_world_m, p_hand_measured_world_m, p_hand_predicted_world_m (K, 3);
    cov_hand_world_m2 (K, 3, 3) position covariance of the Kalman estimate;
    horizon_world_m (K, H, 3) predicted positions at horizon_dt_s, 2*horizon_dt_s, ... ahead.
    """

    t_ns: I64 = field(metadata=_shape())
    p_hand_true_world_m: F64 = field(metadata=_shape(3))
    p_hand_measured_world_m: F64 = field(metadata=_shape(3))
    p_hand_predicted_world_m: F64 = field(metadata=_shape(3))
    cov_hand_world_m2: F64 = field(metadata=_shape(3, 3))
    horizon_world_m: F64 = field(metadata=_shape(None, 3))
    horizon_dt_s: float

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


@dataclass(frozen=True)
class PlanRecord:
    """One (re)plan or deformation of the robot's trajectory.

    kind: "planned" (optimizer output) or "deformed" (after a correction).
    waypoints_rad (W, 7); waypoint_t_ns (W,) absolute session times of the waypoints;
    ee_path_world_m (W, 3) EE positions of the waypoints; theta (F,) weights used.
    """

    t_ns: int
    kind: str
    waypoints_rad: F64 = field(metadata=_shape(None, 7))
    waypoint_t_ns: I64 = field(metadata=_shape(None))
    ee_path_world_m: F64 = field(metadata=_shape(None, 3))
    theta: F64 = field(metadata=_shape(None))


@dataclass(frozen=True)
class ThetaRecord:
    """The learner's estimate θ̂ (F,) at time t_ns, in the task's feature order."""

    t_ns: int
    theta: F64 = field(metadata=_shape(None))


@dataclass(frozen=True)
class EventRecord:
    """A discrete event; kind is one of EVENT_KINDS, detail a small JSON-able dict."""

    t_ns: int
    kind: str
    detail: dict[str, float | int | str] = field(default_factory=dict)


@dataclass(frozen=True)
class CorrectionRecord:
    """One correction (contiguous run of interaction samples), a row of corrections.parquet."""

    index: int
    t_start_ns: int
    t_end_ns: int
    n_samples: int
    effort_l2_Nm: float
    effort_abs_Nm: float
    effort_force_Ns: float
    peak_force_N: float
    theta_before: F64 = field(metadata=_shape(None))
    theta_after: F64 = field(metadata=_shape(None))


def check_arrays(record: object, where: str = "") -> None:
    """Raise SchemaError unless every array field of ``record`` matches its ``shape`` metadata
    (after the sample axis of len(record) for StepBlock/HandBlock), has an integer dtype where
    it is I64, and holds only finite numbers. ``where`` (e.g. the file) prefixes the message."""
    name = type(record).__name__
    lead: tuple[int, ...] = (len(record),) if isinstance(record, StepBlock | HandBlock) else ()
    prefix = f"{where}: " if where else ""
    for f_name, dims, is_i64 in _array_fields(cast(Hashable, type(record))):
        a = np.asarray(getattr(record, f_name))
        want = (*lead, *dims)
        fits = zip(want, a.shape, strict=False)
        if a.ndim != len(want) or any(w is not None and w != d for w, d in fits):
            shown = ", ".join("*" if w is None else str(w) for w in want)
            shown = f"({shown},)" if len(want) == 1 else f"({shown})"
            raise SchemaError(f"{prefix}{name}.{f_name} must have shape {shown}, got {a.shape}")
        if is_i64 and a.dtype.kind not in "iu":
            raise SchemaError(f"{prefix}{name}.{f_name} must be int64 ns, got dtype {a.dtype}")
        if a.dtype.kind == "f" and not np.isfinite(a).all():
            bad = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
            raise SchemaError(f"{prefix}{name}.{f_name}{list(bad)} = {a[bad]} is not finite")


@cache
def _array_fields(cls: Any) -> tuple[tuple[str, tuple[int | None, ...], bool], ...]:
    """(name, shape metadata, is I64) of each array field of a record class (a pure function of
    the class, memoised: `check_arrays` runs once per written block)."""
    return tuple(
        (f.name, tuple(f.metadata[SHAPE_KEY]), f.type == "I64")
        for f in fields(cls)
        if f.metadata.get(SHAPE_KEY) is not None
    )


BlockT = TypeVar("BlockT", "StepBlock", "HandBlock")


def concat_blocks(blocks: Sequence[BlockT]) -> BlockT:
    """One block holding the samples of consecutive `StepBlock`s or `HandBlock`s, in order.

    Array fields are concatenated along the sample axis; scalar fields (``horizon_dt_s``)
    must agree and are kept.
    """
    if not blocks:
        raise SchemaError("concat_blocks needs at least one block")
    first = blocks[0]
    values: dict[str, Any] = {}
    for f in fields(first):
        parts = [getattr(b, f.name) for b in blocks]
        if isinstance(parts[0], np.ndarray):
            values[f.name] = np.concatenate(parts)
        elif any(p != parts[0] for p in parts):
            raise SchemaError(f"concat_blocks: field {f.name!r} differs between blocks")
        else:
            values[f.name] = parts[0]
    return type(first)(**values)
