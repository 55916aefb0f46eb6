"""`AdviceRecord`: one piece of a person's advice to an option learner (topic /human/advice).

The /human/advice payload is a std_msgs/String of compact JSON with sorted keys (like /events):
``{"arrived_t_ns", "chosen", "correct", "decision", "late", "option", "requested_t_ns",
"t_ns", "taken"}``. Times are int64 ns of session time; the message's log time is ``t_ns``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

from phri_data.errors import SchemaError


@dataclass(frozen=True)
class AdviceRecord:
    """Advice at decision ``decision`` (0, 1, … within the episode) of an option learner.

    requested_t_ns / arrived_t_ns: when the robot asked and when the answer came; option: the
    advised option; correct: whether it is the person's best; late: whether it came after the
    decision; taken: whether the robot took it; chosen: the option the robot took there;
    t_ns: the log time, the decision's time (or the arrival, when late)."""

    t_ns: int
    decision: int
    option: str
    correct: bool
    requested_t_ns: int
    arrived_t_ns: int
    late: bool
    taken: bool
    chosen: str


def advice_json(rec: AdviceRecord) -> str:
    """Compact JSON of every field, sorted keys (the /human/advice payload)."""
    if rec.t_ns < 0 or rec.arrived_t_ns < rec.requested_t_ns or rec.decision < 0:
        raise SchemaError(f"AdviceRecord times or decision out of order: {rec!r}")
    if rec.taken and rec.late:
        raise SchemaError(f"AdviceRecord: late advice cannot be taken: {rec!r}")
    return json.dumps(asdict(rec), sort_keys=True, separators=(",", ":"))


def advice_from_json(text: str) -> AdviceRecord:
    """The record of an `advice_json` payload (SchemaError naming what is wrong)."""
    try:
        return AdviceRecord(**json.loads(text))
    except (TypeError, ValueError) as err:
        raise SchemaError(f"/human/advice payload is not an AdviceRecord: {text!r}") from err
