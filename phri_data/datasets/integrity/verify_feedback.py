"""`phri dataset verify` of the feedback tables (format 2.1.0) against the session MCAPs.

A feedback table (`phri_data.store.feedback_tables`) must hold, for every listed session, one
row per message of its kind's topic in the session's MCAP (the source of truth), and be listed
in ``dataset.json`` wherever there are any such messages; its own content is checked by
`check_feedback_rows`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

from phri_data.datasets.integrity.checks import mcap_rel
from phri_data.datasets.integrity.verify_tables import check_feedback_rows
from phri_data.schema.feedback_codec import FEEDBACK_TOPICS
from phri_data.store.feedback_tables import FEEDBACK_TABLES


def feedback_message_counts(message_counts: Mapping[str, int]) -> dict[str, int]:
    """Messages per feedback table view name (``comparisons``, ...) of one session MCAP, from
    its per-topic message counts."""
    return {
        table.name: message_counts.get(FEEDBACK_TOPICS[kind], 0)
        for kind, table in FEEDBACK_TABLES.items()
    }


def feedback_cross_checks(
    sessions: Sequence[str], listed: Mapping[str, Any], facts: Mapping[str, Mapping[str, Any]]
) -> list[tuple[str, str]]:
    """(file, problem) pairs of the feedback tables. ``listed``: the manifest's files;
    ``facts``: per listed file what its check found (a Parquet file's ``table``, a session
    MCAP's ``feedback``: `feedback_message_counts`)."""
    out: list[tuple[str, str]] = []
    for kind, spec in FEEDBACK_TABLES.items():
        table = facts.get(spec.rel, {}).get("table")
        if table is not None:
            out += [(spec.rel, p) for p in check_feedback_rows(table, spec.schema, sessions)]
        if spec.rel in listed and (table is None or "session_id" not in table.column_names):
            continue  # unreadable: reported by its own check
        rows = Counter(table.column("session_id").to_pylist()) if table is not None else Counter()
        for sid in sessions:
            messages = facts.get(mcap_rel(sid), {}).get("feedback", {}).get(spec.name)
            if messages is not None and messages != rows[sid]:
                where = f"{rows[sid]} rows" if spec.rel in listed else "the table is not listed"
                topic = FEEDBACK_TOPICS[kind]
                out.append((spec.rel, f"session {sid!r}: {messages} {topic} messages, {where}"))
    return out
