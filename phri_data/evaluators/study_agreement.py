"""Per session: a replayed learner's weight trajectory against the study robot's logged one.

An imported study session's MCAP holds, on ``/learner/theta``, every weight vector the study
robot logged (t = 0 the initial weights, then one after each update; times in s from the
study's path start). Replaying the learner that stands for the session's study condition
(``map`` for CoRL 2017 B) on the same torques gives θ̂(t) at every logged sample. Compared,
per learned feature i (update gain ≠ 0), with tolerance tol_i = `TOLERANCE_FRACTION` ×
(θ_max,i − θ_min,i) of the task (0.05 for cup and table, 0.5 for laptop):

* ``n_updates``: logged study updates (entries after the initial one);
* ``step_agreement``: fraction of them where the replayed estimate in force at the logged
  time (the last replayed θ̂ at or before it) is within tol_i of the logged one on every
  learned feature;
* ``update_agreement``: update by update, from the study robot's own state: fraction of the
  logged updates that the learner, given the logged θ in force before the interaction sample
  (`forced_updates`) and the profile's plan in force, reproduces within `EXACT_TOLERANCE` =
  1e-4 on every learned feature. A free replay carries every earlier difference forward; this
  one checks each update on its own;
* ``final_diff``: max_i |θ̂_final,i − θ_study_final,i| (weights, the feature's unit⁻¹);
  ``within_target``: final_diff ≤ tol_i on every learned feature.

`summary_rows` groups these per task × condition × learner × profile (n, sessions within
target, median final difference, mean step agreement, update agreement over all updates).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from phri_data.learners.base import Learner, LearnerContext, Observation
    from phri_data.store.mcapfile.decode import DecodedSession

Array = NDArray[np.float64]

TOLERANCE_FRACTION: Final = 0.05
"""Tolerance of a weight as a fraction of its clip range (the issue-11 targets: 0.05 / 0.5)."""
EXACT_TOLERANCE: Final = 1e-4
"""Tolerance of an exact update agreement (the HRI 2018 reconstruction target)."""


def study_weight_history(session: DecodedSession) -> tuple[Array, Array]:
    """(t_s (K,), θ (K, F)) the study robot logged, from the session MCAP's /learner/theta."""
    thetas = session.thetas
    t = np.array([r.t_ns / 1e9 for r in thetas], dtype=np.float64)
    th = np.array([np.asarray(r.theta, dtype=np.float64) for r in thetas], dtype=np.float64)
    return t, th.reshape(len(thetas), -1)


def forced_updates(
    learner: Learner,
    context: LearnerContext,
    observations: Sequence[Observation],
    study_t_s: Array,
    study_theta: Array,
    rng: np.random.Generator,
) -> Array:
    """(K − 1, F): for each logged update k = 1 .. K − 1, the learner's estimate after the
    first interaction sample that updates it from the study's state, i.e. with ``theta_`` set
    to the logged θ in force (the last logged at or before the sample) before every
    interacting sample; NaN where it made no update before the next logged one. The learner
    must read ``theta_`` when it updates (``map``, ``map-onefeat``)."""
    learner.reset(context, rng)
    out = np.full((max(len(study_t_s) - 1, 0), study_theta.shape[1]), np.nan)
    for obs in observations:
        if not obs.interacting:
            continue
        k = max(int(np.searchsorted(study_t_s, obs.t_s, side="right")) - 1, 0)
        learner.theta_ = np.array(study_theta[k], dtype=np.float64)
        version = learner.plan_version_
        learner.observe(obs)
        if learner.plan_version_ != version and k < len(out) and np.isnan(out[k]).all():
            theta = learner.theta_
            out[k] = np.nan if theta is None else theta
    return out


def agreement(
    run_t_s: Array,
    run_theta: Array,
    study_t_s: Array,
    study_theta: Array,
    theta_min: Array,
    theta_max: Array,
    update_gain: Array,
    forced: Array | None = None,
) -> dict[str, Any]:
    """The comparison of the module docstring. run_t_s (N,), run_theta (N, F): the replay's
    θ̂(t) (N ≥ 1, times non-decreasing); study_t_s (K,), study_theta (K, F): the log (K ≥ 1);
    theta_min / theta_max / update_gain (F,) of the task (learned: gain ≠ 0); forced
    (K − 1, F): `forced_updates` (None: no update agreement)."""
    learned = np.asarray(update_gain) != 0
    tol = TOLERANCE_FRACTION * (np.asarray(theta_max) - np.asarray(theta_min))
    k = np.searchsorted(run_t_s, study_t_s[1:], side="right") - 1
    in_force = run_theta[np.maximum(k, 0)]
    diff = np.abs(in_force - study_theta[1:])[:, learned]
    final = np.abs(run_theta[-1] - study_theta[-1])[learned]
    n = len(diff)
    exact = None
    if forced is not None and n:
        forced_diff = np.abs(forced - study_theta[1:])[:, learned]
        exact = float(np.mean(np.all(forced_diff <= EXACT_TOLERANCE, axis=1)))  # NaN fails
    return {
        "n_updates": n,
        "step_agreement": float(np.mean(np.all(diff <= tol[learned], axis=1))) if n else None,
        "update_agreement": exact,
        "final_diff": float(final.max()) if final.size else 0.0,
        "within_target": bool(np.all(final <= tol[learned])),
        "learner_final": [float(v) for v in run_theta[-1]],
        "study_final": [float(v) for v in study_theta[-1]],
    }


def summary_rows(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per task × condition × learner × profile: n, within_target (count), median final_diff,
    mean step agreement (over sessions with updates) and update agreement (over all their
    updates), sorted by the keys."""
    groups: dict[tuple[str, str, str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        key = (str(r["task"]), str(r["condition"]), str(r["learner"]), str(r["profile"]))
        groups.setdefault(key, []).append(r)
    out = []
    for (task, condition, learner, profile), items in sorted(groups.items()):
        steps = [i["step_agreement"] for i in items if i["step_agreement"] is not None]
        forced = [i for i in items if i["update_agreement"] is not None]
        n_forced = sum(int(i["n_updates"]) for i in forced)
        matched = sum(float(i["update_agreement"]) * int(i["n_updates"]) for i in forced)
        out.append(
            {
                "task": task,
                "condition": condition,
                "learner": learner,
                "profile": profile,
                "n": len(items),
                "within_target": sum(bool(i["within_target"]) for i in items),
                "median_final_diff": float(np.median([i["final_diff"] for i in items])),
                "mean_step_agreement": float(np.mean(steps)) if steps else None,
                "update_agreement": matched / n_forced if n_forced else None,
            }
        )
    return out


def render(rows: Sequence[Mapping[str, Any]], plot: str | None) -> list[str]:
    """Markdown lines of the per-task summary (`summary_rows`) and its plot; empty without rows."""
    if not rows:
        return []
    out = [
        "",
        "## Replay vs the study robot, session by session",
        "",
        "Each session of a study condition replayed with the learner standing for it, under the "
        "learner profile named (see `phri_data.learners.profiles`). Within target: final "
        f"weights within {TOLERANCE_FRACTION:g} × the clip range of the study robot's on every "
        "learned feature; step agreement: fraction of the study's logged updates matched to "
        "that tolerance by the free replay; update agreement: fraction of all the logged "
        f"updates reproduced within {EXACT_TOLERANCE:g}, each from the study robot's own "
        "weights. Per session: `study_sessions.parquet`.",
        "",
        "| task | condition | learner | profile | n | within target | median final diff | "
        "step agreement | update agreement |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['task']} | {r['condition']} | {r['learner']} | {r['profile']} | {r['n']} | "
            f"{r['within_target']}/{r['n']} | {r['median_final_diff']:.3g} | "
            f"{_pct(r['mean_step_agreement'])} | {_pct(r['update_agreement'])} |"
        )
    if plot:
        out += ["", f"![final weights, replay vs study robot]({plot})"]
    return out


STUDY_FILE: Final = "study_sessions.parquet"
PLOT_FILE: Final = "plots/study_final.png"


def session_rows(
    outcomes: Sequence[Any], sessions: Mapping[str, Mapping[str, Any]], profiles: Mapping[str, str]
) -> list[dict[str, Any]]:
    """One row per (session × learner) job with a study comparison (`JobOutcome.study`):
    session_id, task, condition, learner, profile and the `agreement` values, in job order."""
    out = []
    for o in outcomes:
        if o.study is None:
            continue
        row = sessions.get(o.session_id) or {}
        out.append(
            {
                "session_id": o.session_id,
                "task": str(row.get("task") or ""),
                "condition": str(row.get("learner") or ""),
                "learner": o.learner,
                "profile": profiles.get(o.session_id, ""),
                **o.study,
            }
        )
    return out


def write_outputs(out_dir: Path, rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """``study_sessions.parquet`` and ``plots/study_final.png`` of `session_rows` (relative
    paths written; nothing without rows)."""
    if not rows:
        return []
    import pyarrow as pa

    from phri_data.evaluators.outputs import write_table
    from phri_data.evaluators.plots import study_final_plot

    schema = pa.schema(
        [
            *[(k, pa.string()) for k in ("session_id", "task", "condition", "learner", "profile")],
            ("n_updates", pa.int64()),
            ("step_agreement", pa.float64()),
            ("update_agreement", pa.float64()),
            ("final_diff", pa.float64()),
            ("within_target", pa.bool_()),
            ("learner_final", pa.list_(pa.float64())),
            ("study_final", pa.list_(pa.float64())),
        ]
    )
    files = [write_table(out_dir, STUDY_FILE, rows, schema)]
    if study_final_plot(out_dir / PLOT_FILE, rows):
        files.append(PLOT_FILE)
    return files


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.1f} %"
