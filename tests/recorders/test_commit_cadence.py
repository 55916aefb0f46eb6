"""`phri record`'s commit cadence: linear total rewrite work, bounded loss on a kill."""

from __future__ import annotations

import itertools

from phri_data.recorders.record import COMMIT_FRACTION, EVERY_SESSION_UNTIL, _commit_due


def _cadence(total: int) -> list[int]:
    """Session counts at which a run of `total` sessions commits (as `record_dataset` does)."""
    commits: list[int] = []
    committed = 0
    for done in range(1, total + 1):
        if done == total or _commit_due(done, committed):
            commits.append(done)
            committed = done
    return commits


def test_small_runs_commit_after_every_session() -> None:
    assert _cadence(EVERY_SESSION_UNTIL) == list(range(1, EVERY_SESSION_UNTIL + 1))


def test_total_rewrite_work_is_linear_in_the_run() -> None:
    for total in (1_000, 100_000, 1_000_000):
        commits = _cadence(total)
        rows_rewritten = sum(commits)  # each commit rewrites the tables of every session so far
        assert rows_rewritten <= (COMMIT_FRACTION + 3) * total + EVERY_SESSION_UNTIL**2
        assert commits[-1] == total
        # a kill loses from the manifest at most 1/COMMIT_FRACTION of what was committed (+1)
        for a, b in itertools.pairwise(commits):
            assert b - a <= a / COMMIT_FRACTION + 1


def test_quadratic_alternative_would_be_far_more() -> None:
    total = 100_000
    assert sum(_cadence(total)) * 100 < total * (total + 1) // 2
