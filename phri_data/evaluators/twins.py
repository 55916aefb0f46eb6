"""Closed loop on real sessions: each imported session re-simulated with its participant's twin.

``phri evaluate IMPORTED --mode closed-loop --twins TWINS.json`` (twins from ``phri calibrate
--per-participant``). A real session cannot be re-simulated as it was (its person is not a
model), so its config is made from its row: the session's task, the twin of its ``participant``
as the human (the twin's parameters; participants not varied: the twin *is* the person), the
session's study profile (`default_profile` of its source), seed 0 and the session's ``index``
(unique per session: its own noise draws), the task's duration. Every learner then runs on the
same twin. The report puts, session by session, the real outcome next to the simulated outcome
of the recorded learner (the learner standing for the session's condition).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

from phri_data.datasets.reader import Dataset
from phri_data.errors import ConfigError
from phri_data.humans.params_file import HumanParamsFile
from phri_data.recorders.config import SessionConfig, simulation_arm
from phri_data.tasks import TASKS

COMPARED = ("effort_l2_Nm", "interaction_time_s")


def twin_configs(ds: Dataset, twins: Mapping[str, HumanParamsFile]) -> dict[str, str]:
    """Session id -> JSON `SessionConfig` of every participant session whose participant has a
    twin; ConfigError naming a participant session without one."""
    from phri_data.learners.profiles import default_profile

    out = {}
    for entry in ds:
        row = entry.row or {}
        person = row.get("participant")
        if not person or row.get("config_json"):
            continue  # a reference demonstration, or a simulated session (its own config)
        twin = twins.get(str(person))
        if twin is None:
            raise ConfigError(
                f"--twins: no twin of participant {person!r} (session {entry.session_id!r}); "
                f"twins: {', '.join(sorted(twins))}"
            )
        config = SessionConfig(
            session_id=entry.session_id,
            index=int(row.get("index") or 0),
            task=entry.task,
            learner=str(row.get("learner") or "none"),
            human=twin.model,
            seed=0,
            vary_participants=False,
            human_overrides=tuple(sorted(twin.params.items())),
            profile=default_profile(row.get("source")),
            arm=simulation_arm(TASKS.get(entry.task)),
        )
        out[entry.session_id] = json.dumps(config.to_dict(), sort_keys=True)
    if not out:
        raise ConfigError(f"--twins: {ds.path} has no participant session to re-simulate")
    return out


def twin_rows(
    sessions: Mapping[str, Mapping[str, Any]], metric_rows: Sequence[Mapping[str, Any]]
) -> list[dict[str, Any]]:
    """Per re-simulated session: participant, task, condition, learner, and the real and twin
    values of `COMPARED` (the twin's under the recorded learner)."""
    out = []
    for m in metric_rows:
        row = sessions.get(str(m["session_id"]))
        if row is None or not row.get("participant") or m["learner"] != row.get("learner"):
            continue
        item = {
            "session_id": m["session_id"],
            "participant": row["participant"],
            "task": row["task"],
            "condition": row.get("condition"),
            "learner": m["learner"],
        }
        for metric in COMPARED:
            item[f"real_{metric}"] = row.get(metric)
            item[f"twin_{metric}"] = m.get(metric)
        out.append(item)
    return out


def render_twins(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The report section (Markdown lines) of `twin_rows`; empty without rows."""
    if not rows:
        return []
    lines = [
        "",
        "## Real sessions and their twins",
        "",
        "Each real session re-simulated with its participant's twin and the learner of its "
        "condition: the real outcome, the twin's, and their ratio.",
        "",
        "| session | participant | task | condition | learner | effort real | effort twin | "
        "ratio | interaction time real | interaction time twin | ratio |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = []
        for metric in COMPARED:
            real, twin = r[f"real_{metric}"], r[f"twin_{metric}"]
            cells += [_num(real), _num(twin), _ratio(twin, real)]
        lines.append(
            f"| {r['session_id']} | {r['participant']} | {r['task']} | {r['condition']} | "
            f"{r['learner']} | " + " | ".join(cells) + " |"
        )
    return lines


def _num(value: Any) -> str:
    return "-" if value is None or not math.isfinite(float(value)) else f"{float(value):.4g}"


def _ratio(a: Any, b: Any) -> str:
    if a is None or b is None or not float(b):
        return "-"
    return f"{float(a) / float(b):.2f}"
