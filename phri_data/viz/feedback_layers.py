"""The feedback layers of `phri view`: comparisons, demonstrations and e-stops, in 3D and on the
timeline, each entity sent as columns (one ``send_columns`` call) on the session timeline.

| entity | archetype | what |
|---|---|---|
| ``/world/feedback/comparison`` | LineStrips3D | the two compared EE paths A, B (1) |
| ``/world/feedback/demonstration`` | LineStrips3D | each demonstrated EE path, from its start |
| ``/world/feedback/estop`` | Points3D | each e-stop, at the EE position of the stop |
| ``/events/feedback`` | TextLog | one line per record when it reached the robot (2) |

(1) when the pair is shown both are drawn alike; when answered, the chosen one thick in its
saturated hue, the other thin and dim (`send_comparisons`). (2) `feedback_text`:
"comparison 2: chose B (active query, 1.4 s)", "demonstration 0: 0.0–3.0 s",
"e-stop 0 (keep-out)".

Line strips and points stay drawn (Rerun's latest-at) until the next record of their kind.
Positions are world frame (m); times are the records' own session times plus
`SessionStreams.feedback_offset_ns` (ns).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Final

import numpy as np
import rerun as rr

from phri_data.schema.feedback import (
    FEEDBACK_KINDS,
    ComparisonRecord,
    DemonstrationRecord,
    EStopRecord,
    Feedback,
    feedback_kind,
    feedback_time_ns,
)
from phri_data.viz.feedback_streams import shown_time_ns
from phri_data.viz.layers import WORLD_ROOT, in_world
from phri_data.viz.streams import I64, SessionStreams
from phri_data.viz.timeline import time_column

COMPARISON_ENTITY: Final = f"{WORLD_ROOT}/feedback/comparison"
DEMONSTRATION_ENTITY: Final = f"{WORLD_ROOT}/feedback/demonstration"
ESTOP_ENTITY: Final = f"{WORLD_ROOT}/feedback/estop"
FEEDBACK_LOG: Final = "/events/feedback"

Rgb = tuple[int, int, int]
PATH_COLORS: Final[Mapping[str, Rgb]] = {"A": (0, 190, 210), "B": (235, 70, 150)}
"""Hue of each compared path (Rerun ignores a line's alpha, so dimming mixes in grey)."""
DEMONSTRATION_COLOR: Final[Rgb] = (150, 200, 20)
ESTOP_COLOR: Final[Rgb] = (255, 0, 0)
DIM_GREY: Final[Rgb] = (128, 128, 128)
DIM_SHARE: Final = 0.7
"""Share of `DIM_GREY` in the colour of the path not chosen."""
SHOWN_RADIUS_M: Final = 0.005
CHOSEN_RADIUS_M: Final = 0.009
OTHER_RADIUS_M: Final = 0.0025
DEMONSTRATION_RADIUS_M: Final = 0.006
ESTOP_RADIUS_M: Final = 0.025


def dimmed(color: Rgb) -> Rgb:
    """``color`` mixed with `DIM_SHARE` of `DIM_GREY` (lower saturation, same hue)."""
    r, g, b = (
        round((1 - DIM_SHARE) * c + DIM_SHARE * grey)
        for c, grey in zip(color, DIM_GREY, strict=True)
    )
    return (r, g, b)


def send_feedback(rec: rr.RecordingStream, s: SessionStreams) -> None:
    """Every feedback layer of the module docstring table (nothing for a session without)."""
    if not s.feedback:
        return
    comparisons = [r for r in s.feedback if isinstance(r, ComparisonRecord)]
    demonstrations = [r for r in s.feedback if isinstance(r, DemonstrationRecord)]
    estops = [r for r in s.feedback if isinstance(r, EStopRecord)]
    send_comparisons(rec, comparisons, s.feedback_offset_ns)
    send_demonstrations(rec, demonstrations, s.feedback_offset_ns)
    send_estops(rec, estops, s.feedback_offset_ns)
    send_feedback_log(rec, s.feedback, s.feedback_offset_ns)


def send_comparisons(
    rec: rr.RecordingStream, comparisons: Sequence[ComparisonRecord], offset_ns: int
) -> None:
    """Two rows per comparison, two strips each (A then B): when shown (t_ns) both at
    `SHOWN_RADIUS_M` in their hue; when answered (t_ns + response_time_ns) the chosen one at
    `CHOSEN_RADIUS_M` in its hue, the other at `OTHER_RADIUS_M` `dimmed`."""
    if not comparisons:
        return
    times, strips, colors, radii, labels = [], [], [], [], []
    for c in comparisons:
        paths = (c.ee_path_a_world_m, c.ee_path_b_world_m)
        times += [c.t_ns, c.t_ns + c.response_time_ns]
        strips += [*paths, *paths]
        colors += [PATH_COLORS["A"], PATH_COLORS["B"]]
        radii += [SHOWN_RADIUS_M, SHOWN_RADIUS_M]
        labels += [f"comparison {c.index}: A", f"comparison {c.index}: B"]
        for side, name in enumerate(("A", "B")):
            chosen = side == c.chosen
            colors.append(PATH_COLORS[name] if chosen else dimmed(PATH_COLORS[name]))
            radii.append(CHOSEN_RADIUS_M if chosen else OTHER_RADIUS_M)
            labels.append(f"comparison {c.index}: {name}" + (" (chosen)" if chosen else ""))
    in_world(rec, COMPARISON_ENTITY)
    rec.send_columns(
        COMPARISON_ENTITY,
        indexes=[time_column(np.array(times, dtype=np.int64) + np.int64(offset_ns))],
        columns=rr.LineStrips3D.columns(
            strips=strips, colors=colors, radii=radii, labels=labels
        ).partition(lengths=[2] * len(times)),
    )


def send_demonstrations(
    rec: rr.RecordingStream, demonstrations: Sequence[DemonstrationRecord], offset_ns: int
) -> None:
    """One row per demonstration at its t_start_ns: its EE path (W, 3) m."""
    if not demonstrations:
        return
    in_world(rec, DEMONSTRATION_ENTITY)
    rec.log(
        DEMONSTRATION_ENTITY,
        rr.LineStrips3D.from_fields(colors=[DEMONSTRATION_COLOR], radii=DEMONSTRATION_RADIUS_M),
        static=True,
    )
    rec.send_columns(
        DEMONSTRATION_ENTITY,
        indexes=[time_column(_times(demonstrations, offset_ns))],
        columns=rr.LineStrips3D.columns(
            strips=[d.ee_path_world_m for d in demonstrations],
            labels=[f"demonstration {d.index}" for d in demonstrations],
        ),
    )


def send_estops(rec: rr.RecordingStream, estops: Sequence[EStopRecord], offset_ns: int) -> None:
    """One row per e-stop at its t_ns: a marker at ee_pos_world_m (3,) m."""
    if not estops:
        return
    in_world(rec, ESTOP_ENTITY)
    rec.log(
        ESTOP_ENTITY,
        rr.Points3D.from_fields(colors=[ESTOP_COLOR], radii=ESTOP_RADIUS_M),
        static=True,
    )
    rec.send_columns(
        ESTOP_ENTITY,
        indexes=[time_column(_times(estops, offset_ns))],
        columns=rr.Points3D.columns(
            positions=np.stack([e.ee_pos_world_m for e in estops]),
            labels=[f"e-stop {e.index} ({e.reason})" for e in estops],
        ),
    )


def send_feedback_log(rec: rr.RecordingStream, records: Sequence[Feedback], offset_ns: int) -> None:
    """`FEEDBACK_LOG`: `feedback_text` of each record at its `feedback_time_ns` (an e-stop at
    level WARN, the others INFO)."""
    ordered = sorted(records, key=feedback_time_ns)
    t = np.array([feedback_time_ns(r) for r in ordered], dtype=np.int64) + np.int64(offset_ns)
    rec.send_columns(
        FEEDBACK_LOG,
        indexes=[time_column(t)],
        columns=rr.TextLog.columns(
            text=[feedback_text(r) for r in ordered],
            level=["WARN" if isinstance(r, EStopRecord) else "INFO" for r in ordered],
        ),
    )


def feedback_text(record: Feedback) -> str:
    """One timeline line: "comparison 2: chose B (active query, 1.4 s)" (response time),
    "demonstration 0: 0.0–3.0 s" (session times), "e-stop 0 (keep-out)"."""
    if isinstance(record, ComparisonRecord):
        side = "AB"[record.chosen]
        seconds = record.response_time_ns / 1e9
        return f"comparison {record.index}: chose {side} ({record.query} query, {seconds:.1f} s)"
    if isinstance(record, DemonstrationRecord):
        start, end = record.t_start_ns / 1e9, record.t_end_ns / 1e9
        return f"demonstration {record.index}: {start:.1f}–{end:.1f} s"
    return f"e-stop {record.index} ({record.reason})"


def feedback_counts(records: Sequence[Feedback]) -> dict[str, int]:
    """Records per `feedback_kind`, in `FEEDBACK_KINDS` order, kinds without one left out."""
    kinds = [feedback_kind(r) for r in records]
    return {kind: kinds.count(kind) for kind in FEEDBACK_KINDS if kind in kinds}


def _times(records: Sequence[Feedback], offset_ns: int) -> I64:
    return np.array([shown_time_ns(r) for r in records], dtype=np.int64) + np.int64(offset_ns)
