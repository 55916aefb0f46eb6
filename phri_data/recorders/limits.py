"""The ranges of `phri record`'s and `phri experiment`'s numeric settings, in a module that imports
nothing (the `phri` command's ``--help`` states them without loading the simulator)."""

from __future__ import annotations

MAX_SESSIONS = 1_000_000
"""Most sessions in one `RecordConfig` (each is one row of sessions.parquet, kept in memory)."""
MAX_SEED = 2**63 - 1
"""Largest base seed: the ``seed`` column of sessions.parquet is int64."""
BLOCK_S = 0.1
"""Physics block (s): the loop rolls out 100 ms at a time, so a session lasts whole blocks."""
MAX_EPISODES = 1000
"""Most episodes in one campaign."""
MAX_DURATION_S = 600.0
"""Longest session (s), 40 times the studies' 15 s. The loop holds the whole session's 1 kHz
state in memory: about 1 MB per simulated second (measured 0.8 MB/s peak RSS: 120 B of MuJoCo
state per step, sensors and the step table), so about 0.6 GB per parallel session at 600 s."""
MAX_FEEDBACK_EVENTS = 1000
"""Longest curve (feedback events) `phri experiment` reports (`--max-events`)."""
