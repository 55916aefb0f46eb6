"""Read a session MCAP's feedback topics (comparisons, demonstrations, e-stops) for the viewer.

The topics are those of `phri_data.schema.feedback_codec.FEEDBACK_TOPICS`; each message is
decoded with the codec's own `decode_feedback` (the exact inverse of what the recorder wrote),
so the viewer draws the records themselves (`phri_data.schema.feedback`). The topics are
optional: a session without them has no feedback and views exactly as before.

The records keep the times of their own session (int64 ns since its start); a campaign view
adds its episode offset when it draws them (`SessionStreams.feedback_offset_ns`), as the event
objects keep their own ``t_ns``.
"""

from __future__ import annotations

from typing import Final

from phri_data.errors import DatasetError, ViewerError
from phri_data.schema.feedback import DemonstrationRecord, Feedback, feedback_time_ns
from phri_data.schema.feedback_codec import FEEDBACK_TOPICS
from phri_data.store.mcapfile.decode import decode_feedback_messages
from phri_data.store.mcapfile.scan import McapScan

FEEDBACK_VIEW_TOPICS: Final = tuple(FEEDBACK_TOPICS.values())
"""The feedback topics `phri view` decodes (``/human/comparison``, ``/human/demonstration``,
``/human/estop``)."""


def decode_feedback_topics(scan: McapScan) -> tuple[Feedback, ...]:
    """Every feedback record of ``scan``, in `phri_data.schema.feedback.feedback_order`; ()
    without the topics (the session decoder's own `decode_feedback_messages`).

    Raises ViewerError naming the file, topic and log time of a message that does not decode.
    """
    try:
        return decode_feedback_messages(scan.messages, str(scan.path))
    except DatasetError as err:
        raise ViewerError(str(err)) from err


def shown_time_ns(record: Feedback) -> int:
    """When the viewer first draws a record (ns, its session's time): a comparison's pair when
    it was shown, a demonstration at its start, an e-stop at its press."""
    if isinstance(record, DemonstrationRecord):
        return record.t_start_ns
    return record.t_ns


def last_time_ns(records: tuple[Feedback, ...]) -> int | None:
    """The latest `feedback_time_ns` of ``records`` (ns), None when there is none."""
    return max((feedback_time_ns(r) for r in records), default=None)
