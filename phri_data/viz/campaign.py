"""`phri view DATASET --campaign ID`: every episode of a campaign on one session-time axis.

A campaign (``phri record --episodes K``) is K sessions of one dataset that share
``campaign_id`` in ``tables/sessions.parquet`` and are numbered by ``episode``. Its recording
holds them all, in episode order, on the one duration timeline `TIMELINE`, each episode's
times shifted by the summed lengths of the episodes before it:

    start_e = Σ_{j<e} max(round(duration_s_j · 1e9), feedback_end_j)   (int64 ns)

Each episode's ``duration_s`` (s, from sessions.parquet) is rounded to whole ns once;
feedback_end_j (ns) is the time of episode j's last feedback record, 0 without (comparisons
asked after the task are answered after its end: `placed_episode`). The shifts are integer
sums, so no float error builds up over the episodes; episode e's own time t
(ns since its start) is ``start_e + t`` on the axis, for the arm (Rerun's importer,
`phri_data.viz.timeline.send_mcap`) and every layer alike, so the arm, the plots and θ̂ run on
from episode 0 to K − 1. An episode's last messages at t = duration (its end events, last
plan) share their instant with the next episode's first ones, which are sent later and so are
what the viewer shows there. The episodes present are laid out in ``episode`` order, gaps
in the numbering (a split dataset) included.

Episode e's start is a `EPISODE_LOG` text-log row ``episode e: <session id>`` (in the events
panel and a marker on the time line), and the info panel (`campaign_markdown`) holds a table
of the episodes (start on the axis, duration, corrections, effort, regret, ...), the facts the
episodes share and, per episode, the facts that differ.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
import rerun as rr

from phri_data.datasets.integrity.checks import mcap_rel
from phri_data.datasets.reader import Dataset, open_dataset
from phri_data.errors import ViewerError
from phri_data.viz import layers
from phri_data.viz.blueprint import default_blueprint
from phri_data.viz.feedback_streams import last_time_ns
from phri_data.viz.recording import (
    LoadedSession,
    Target,
    human_params_lines,
    open_recording,
    send_session,
    send_session_layers,
)
from phri_data.viz.streams import SessionStreams
from phri_data.viz.timeline import time_column

EPISODE_LOG: Final = "/events/episode"
"""Text log with one row ``episode e: <session id>`` at each episode's start."""
EPISODE_COLUMNS: Final = (
    ("duration_s", "duration (s)", ".3f"),
    ("n_corrections", "corrections", "d"),
    ("interaction_time_s", "interaction (s)", ".3f"),
    ("effort_l2_Nm", "effort ‖τ_H‖ (N·m)", ".4g"),
    ("regret", "regret", ".4g"),
    ("episode_return", "return", ".4g"),
    ("final_distance", "final distance (m)", ".4g"),
)
"""sessions.parquet columns of the info panel's episode table (those present): name, header,
format."""


@dataclass(frozen=True)
class Episode:
    """One episode: its number, session, MCAP, start on the campaign axis and length there (both
    int64 ns: its duration, or up to its last feedback, `placed_episode`) and its
    sessions.parquet row."""

    episode: int
    session_id: str
    mcap_path: Path
    start_ns: int
    duration_ns: int
    row: Mapping[str, Any]


@dataclass(frozen=True)
class Campaign:
    """The episodes of ``campaign_id`` in dataset ``dataset_dir``, in episode order."""

    dataset_dir: Path
    campaign_id: str
    episodes: tuple[Episode, ...]

    @property
    def duration_ns(self) -> int:
        """Summed episode lengths (ns): the end of the last episode on the axis."""
        last = self.episodes[-1]
        return last.start_ns + last.duration_ns


@dataclass(frozen=True)
class CampaignResult:
    """What `build_campaign_rrd` wrote: the campaign, its sessions in episode order, the θ̂
    series labels, and (MCAP, `describe_recovery` line) per damaged episode."""

    rrd_path: Path | None
    """The .rrd written; None when the recording was streamed to a viewer."""
    campaign_id: str
    session_ids: tuple[str, ...]
    duration_ns: int
    learners: tuple[str, ...]
    recoveries: tuple[tuple[Path, str], ...]


def campaign_ids(ds: Dataset) -> list[str]:
    """The campaign ids of ``ds`` in manifest order (empty: no session is in a campaign)."""
    found = (entry.row.get("campaign_id") for entry in ds if entry.row is not None)
    return list(dict.fromkeys(str(c) for c in found if c is not None))


def shown_ids(ids: Sequence[str]) -> str:
    """The first five ids, comma-separated, ``...`` when there are more."""
    return ", ".join(ids[:5]) + (", ..." if len(ids) > 5 else "")


def resolve_campaign(path: Path, campaign_id: str) -> Campaign:
    """The campaign ``campaign_id`` of the dataset folder ``path``; ViewerError (one line
    naming the bad value) for a file, an unknown id (listing the valid ones), a dataset
    without campaigns, a repeated or missing episode number, a bad duration or a missing MCAP.
    Its episodes start at their summed durations; `build_campaign_rrd` moves those after one
    whose feedback outlasts its task (`placed_episode`)."""
    if not path.exists():
        raise ViewerError(f"{path}: no such file or dataset folder")
    if not path.is_dir():
        raise ViewerError(f"{path}: --campaign applies to a dataset folder, not to an MCAP file")
    ds = open_dataset(path)
    ids = campaign_ids(ds)
    if not ids:
        raise ViewerError(
            f"{path}: no session of this dataset is part of a campaign, so --campaign "
            f"{campaign_id!r} cannot apply (record one with `phri record ... --episodes K`)"
        )
    if campaign_id not in ids:
        raise ViewerError(
            f"{path}: no campaign {campaign_id!r}; pass --campaign ID ({shown_ids(ids)})"
        )
    rows = [e.row for e in ds if e.row is not None and e.row.get("campaign_id") == campaign_id]
    numbered: dict[int, Mapping[str, Any]] = {}
    for row in rows:
        sid, number = str(row["session_id"]), row.get("episode")
        if number is None:
            raise ViewerError(
                f"{ds.sessions_table}: session {sid!r} of campaign {campaign_id!r} has a null "
                "episode number"
            )
        if int(number) in numbered:
            raise ViewerError(
                f"{ds.sessions_table}: campaign {campaign_id!r} has episode {number} twice "
                f"({numbered[int(number)]['session_id']!r} and {sid!r})"
            )
        numbered[int(number)] = row
    episodes, start = [], 0
    for number, kept in sorted(numbered.items()):
        sid = str(kept["session_id"])
        duration_ns = episode_duration_ns(kept.get("duration_s"), ds.sessions_table, sid)
        mcap = path / mcap_rel(sid)
        if not mcap.is_file():
            raise ViewerError(f"{mcap}: session {sid!r} has no MCAP file")
        episodes.append(Episode(number, sid, mcap, start, duration_ns, kept))
        start += duration_ns
    return Campaign(path, campaign_id, tuple(episodes))


def episode_duration_ns(value: object, table: Path, session_id: str) -> int:
    """``duration_s`` (s) rounded to whole ns; ViewerError unless it is finite and > 0."""
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ViewerError(
            f"{table}: session {session_id!r}: duration_s is {value!r}, not a positive number "
            "of seconds, so the episodes after it cannot be placed on the campaign's time axis"
        )
    return round(float(value) * 1e9)


def build_campaign_rrd(
    campaign: Campaign, target: Target, evaluation_dir: Path | None = None
) -> CampaignResult:
    """Send the recording of every episode of ``campaign`` to ``target`` (an .rrd path or a
    `NativeViewer`; module docstring); errors as `phri_data.viz.recording.build_rrd`, for any
    one episode."""
    rec = open_recording(campaign.campaign_id, target)
    loaded: list[LoadedSession] = []
    placed: list[Episode] = []
    with tempfile.TemporaryDirectory(prefix="phri-view-") as tmp:
        try:
            for i, episode in enumerate(campaign.episodes):
                scratch = Path(tmp) / f"e{i}"
                scratch.mkdir()
                start = placed[-1].start_ns + placed[-1].duration_ns if placed else 0
                one = send_session(rec, episode.mcap_path, scratch, evaluation_dir, start)
                if not loaded:
                    first = one.streams
                    force = layers.force_source(first)
                    rec.send_blueprint(default_blueprint(first.feature_names, force))
                send_session_layers(rec, one.streams, one.series)
                loaded.append(one)
                placed.append(placed_episode(episode, start, one.streams))
            campaign = dataclasses.replace(campaign, episodes=tuple(placed))
            send_episode_markers(rec, campaign.episodes)
            labels = tuple(dict.fromkeys(s.label for one in loaded for s in one.series))
            layers.send_info(rec, campaign_markdown(campaign, loaded, labels))
        finally:
            rec.flush(timeout_sec=120.0)
            rec.disconnect()
    recoveries = tuple(
        (e.mcap_path, one.recovery)
        for e, one in zip(campaign.episodes, loaded, strict=True)
        if one.recovery is not None
    )
    sessions = tuple(e.session_id for e in campaign.episodes)
    rrd_path = target if isinstance(target, Path) else None
    return CampaignResult(
        rrd_path, campaign.campaign_id, sessions, campaign.duration_ns, labels, recoveries
    )


def placed_episode(episode: Episode, start_ns: int, streams: SessionStreams) -> Episode:
    """``episode`` at ``start_ns`` on the axis, its length the longer of its duration and its
    last feedback's time (ns; comparisons asked after the task are answered after its end)."""
    feedback_end = last_time_ns(streams.feedback)
    length = max(episode.duration_ns, feedback_end or 0)
    return dataclasses.replace(episode, start_ns=start_ns, duration_ns=length)


def send_episode_markers(rec: rr.RecordingStream, episodes: Sequence[Episode]) -> None:
    """One `EPISODE_LOG` row ``episode e: <session id>`` at each episode's start (ns)."""
    rec.send_columns(
        EPISODE_LOG,
        indexes=[time_column(np.array([e.start_ns for e in episodes], dtype=np.int64))],
        columns=rr.TextLog.columns(
            text=[f"episode {e.episode}: {e.session_id}" for e in episodes],
            level=["INFO"] * len(episodes),
        ),
    )


def campaign_markdown(
    campaign: Campaign, loaded: Sequence[LoadedSession], learners: Sequence[str]
) -> str:
    """The info panel: the episode table, the facts every episode shares, per episode the
    facts that differ, damaged-file notes and the θ̂ series."""
    episodes = campaign.episodes
    total_s = campaign.duration_ns / 1e9
    lines = [
        f"# Campaign `{campaign.campaign_id}`",
        "",
        f"{len(episodes)} episodes, {total_s:.3f} s in all on `session_time`: each episode "
        "starts where the one before it ends (its duration, or its last feedback if later).",
        "",
    ]
    for e, one in zip(episodes, loaded, strict=True):
        if one.recovery is not None:
            lines += [f"> **Damaged file, episode {e.episode}:** {one.recovery}", ""]
    present = [c for c in EPISODE_COLUMNS if any(e.row.get(c[0]) is not None for e in episodes)]
    lines += ["| episode | session | starts at (s) | " + " | ".join(c[1] for c in present) + " |"]
    lines += ["|---" * (3 + len(present)) + "|"]
    for e in episodes:
        cells = [str(e.episode), f"`{e.session_id}`", f"{e.start_ns / 1e9:.3f}"]
        cells += [_number(e.row.get(k), spec) for k, _, spec in present]
        lines += ["| " + " | ".join(cells) + " |"]
    facts = [dict(one.streams.facts) for one in loaded]
    shared = {k: v for k, v in facts[0].items() if all(f.get(k) == v for f in facts)}
    lines += ["", "## Shared facts", "", "| fact | value |", "|---|---|"]
    lines += [f"| {k} | `{v}` |" for k, v in sorted(shared.items()) if k != "human_params"]
    lines += human_params_lines(shared.get("human", "?"), str(shared.get("human_params", "")))
    for e, own in zip(episodes, facts, strict=True):
        differ = {k: v for k, v in own.items() if k not in shared}
        if differ:
            lines += ["", f"## Episode {e.episode}", "", "| fact | value |", "|---|---|"]
            lines += [f"| {k} | `{v}` |" for k, v in sorted(differ.items())]
    if learners:
        lines += ["", "## θ̂ series", ""] + [f"- {name}" for name in learners]
    return "\n".join(lines) + "\n"


def _number(value: object, spec: str) -> str:
    """``value`` in format ``spec``; "–" for a null or non-number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return "–"
    return format(int(value) if spec == "d" else float(value), spec)
