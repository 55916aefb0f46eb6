"""Replay on imported study logs: how each learner compares with what the study's robot learned.

An imported session (`phri_data.importers`, ``source`` other than ``"simulation"``)
stores the weights the study robot actually learned online: ``theta_final`` (the last logged
estimate) and its ``final_regret``, scored by the importer with the same
`phri_data.evaluators.replay.theta_scores` that scores a replayed learner. `comparison_rows`
pairs them per (session × learner) with the learner's final estimate from replaying the same
torque sequence, and groups them per task × study condition (the session's ``learner``: the
package learner that stands for the study's condition, e.g. ``map`` for CoRL 2017 B) ×
replayed learner:

* ``n`` sessions; ``learner_theta`` / ``study_theta``: mean final task weights (θ without the
  fixed efficiency weight) of the replayed learner and of the study robot;
* ``theta_gap``: mean ‖θ̂_learner − θ̂_study‖₂ over the sessions;
* ``learner_final_regret`` / ``study_final_regret``: mean final regret of each.

Reference sessions (optimal demonstrations, human ``reference``) are never replayed.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any, Final

import numpy as np

SIMULATION: Final = "simulation"
REFERENCE_HUMAN: Final = "reference"
"""``human`` of an imported reference session (`phri_data.importers.base.REFERENCE`)."""


def is_logged(row: Mapping[str, Any] | None) -> bool:
    """Whether a sessions.parquet row is an imported study log (not a simulated session)."""
    source = (row or {}).get("source")
    return bool(source) and source != SIMULATION


def is_reference(row: Mapping[str, Any] | None) -> bool:
    """Whether a sessions.parquet row is an imported reference session (no interaction)."""
    return is_logged(row) and (row or {}).get("human") == REFERENCE_HUMAN


def citations(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The distinct study citations of imported session rows (from human_params_json)."""
    out: list[str] = []
    for row in rows:
        if not is_logged(row):
            continue
        try:
            cite = json.loads(row.get("human_params_json") or "{}").get("citation")
        except (ValueError, AttributeError):
            cite = None
        if isinstance(cite, str) and cite not in out:
            out.append(cite)
    return out


def comparison_rows(
    sessions: Mapping[str, Mapping[str, Any]],
    metric_rows: Sequence[Mapping[str, Any]],
    final_thetas: Mapping[tuple[str, str], Sequence[float]],
) -> list[dict[str, Any]]:
    """Rows of the comparison (see the module docstring), sorted by task, condition, learner.

    sessions: session id -> sessions.parquet row; metric_rows: the evaluation's rows;
    final_thetas: (session id, learner) -> the learner's final θ̂ (F,).
    """
    groups: dict[tuple[str, str, str], list[tuple[Any, ...]]] = {}
    for m in metric_rows:
        sid, learner = str(m["session_id"]), str(m["learner"])
        row = sessions.get(sid)
        final = final_thetas.get((sid, learner))
        if not is_logged(row) or row is None or final is None:
            continue
        study = row.get("theta_final")
        if study is None or len(study) != len(final):
            continue
        key = (str(row["task"]), str(row.get("learner") or ""), learner)
        groups.setdefault(key, []).append(
            (
                np.asarray(final, dtype=np.float64),
                np.asarray(study, dtype=np.float64),
                m.get("final_regret"),
                row.get("final_regret"),
            )
        )
    out = []
    for (task, condition, learner), items in sorted(groups.items()):
        mine = np.array([i[0] for i in items])
        theirs = np.array([i[1] for i in items])
        out.append(
            {
                "task": task,
                "condition": condition,
                "learner": learner,
                "n": len(items),
                "learner_theta": [float(v) for v in mine[:, 1:].mean(axis=0)],
                "study_theta": [float(v) for v in theirs[:, 1:].mean(axis=0)],
                "theta_gap": float(np.linalg.norm(mine - theirs, axis=1).mean()),
                "learner_final_regret": _mean([i[2] for i in items]),
                "study_final_regret": _mean([i[3] for i in items]),
            }
        )
    return out


def render_comparison(rows: Sequence[Mapping[str, Any]], cites: Sequence[str]) -> list[str]:
    """The report section (Markdown lines) of `comparison_rows`; empty without rows."""
    if not rows:
        return []
    source = "; ".join(cites) if cites else "the imported study"
    out = [
        "",
        "## Replay on real study logs: learners vs the study robot's online weights",
        "",
        f"Source: {source}. Each learner replayed the logged torque sequences; the study robot's "
        "final weights and final regret are those it actually learned online (its logged "
        "weights, scored with the same definitions). Condition = the learner standing for the "
        "study condition the session was recorded under. Weights: mean final task weights "
        "(efficiency weight fixed at 1 omitted); gap = mean ‖θ̂ learner − θ̂ study‖. The study "
        "robots deformed with μ = 0.01 rad/(N·m) per sample, the step of the `corl2017` "
        "learner profile (the `dense` profile's 0.002 is tuned for simulated samples).",
        "",
        "| task | condition | learner | n | final weights (learner) | final weights (study "
        "robot) | gap | final regret (learner) | final regret (study robot) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['task']} | {r['condition']} | {r['learner']} | {r['n']} | "
            f"{_vec(r['learner_theta'])} | {_vec(r['study_theta'])} | {_num(r['theta_gap'])} | "
            f"{_num(r['learner_final_regret'])} | {_num(r['study_final_regret'])} |"
        )
    return out


def _mean(values: Sequence[Any]) -> float | None:
    vals = [float(v) for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


def _num(value: Any) -> str:
    return "-" if value is None else f"{float(value):.4g}"


def _vec(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in values) + "]"
