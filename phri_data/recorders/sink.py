"""Where a running session sends its records: an MCAP file, or nowhere (closed-loop evaluation)."""

from __future__ import annotations

from typing import Protocol

from phri_data.schema.advice import AdviceRecord
from phri_data.schema.feedback import ComparisonRecord, DemonstrationRecord, EStopRecord, Feedback
from phri_data.schema.records import EventRecord, HandBlock, PlanRecord, StepBlock, ThetaRecord


class SessionSink(Protocol):
    """The record stream of one session (`SessionMcapWriter` is the file implementation)."""

    def write_steps(self, block: StepBlock) -> None: ...

    def write_hand(self, block: HandBlock) -> None: ...

    def write_plan(self, rec: PlanRecord) -> None: ...

    def write_theta(self, rec: ThetaRecord) -> None: ...

    def write_event(self, rec: EventRecord) -> None: ...

    def write_advice(self, rec: AdviceRecord) -> None: ...

    def write_comparison(self, rec: ComparisonRecord) -> None: ...

    def write_demonstration(self, rec: DemonstrationRecord) -> None: ...

    def write_estop(self, rec: EStopRecord) -> None: ...

    def flush(self) -> None: ...


class NullSink:
    """Discards every record: a session simulated only for its in-memory outcome."""

    def write_steps(self, block: StepBlock) -> None:
        return None

    def write_hand(self, block: HandBlock) -> None:
        return None

    def write_plan(self, rec: PlanRecord) -> None:
        return None

    def write_theta(self, rec: ThetaRecord) -> None:
        return None

    def write_event(self, rec: EventRecord) -> None:
        return None

    def write_advice(self, rec: AdviceRecord) -> None:
        return None

    def write_comparison(self, rec: ComparisonRecord) -> None:
        return None

    def write_demonstration(self, rec: DemonstrationRecord) -> None:
        return None

    def write_estop(self, rec: EStopRecord) -> None:
        return None

    def flush(self) -> None:
        return None


def write_feedback(sink: SessionSink, rec: Feedback) -> None:
    """Send a comparison, demonstration or e-stop to its own method of `sink`."""
    if isinstance(rec, ComparisonRecord):
        sink.write_comparison(rec)
    elif isinstance(rec, DemonstrationRecord):
        sink.write_demonstration(rec)
    else:
        sink.write_estop(rec)
