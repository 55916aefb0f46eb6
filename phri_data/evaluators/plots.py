"""PNG plots of an evaluation (matplotlib, Agg, no pyplot: no global figure state).

* ``plots/<metric>.png`` for effort (``effort_l2_Nm``), interaction time
  (``interaction_time_s``) and regret (``regret``; ``final_regret`` in replay, where executed
  regret is not scored): one panel per task, a box per learner (median, IQR, 1.5 IQR whiskers)
  with every session as a point on top (fixed horizontal spread, no random jitter).
* ``plots/theta_<task>.png``: θ̂(t) per feature (one panel each), a thin line per session and
  the mean over sessions in bold per learner, θ* dashed.
* ``plots/curve_<task>.png`` (campaigns of episodes, `phri_data.evaluators.curves`): learning
  curves, the mean over participants per episode with its 95 % CI band, per learner.
* ``plots/study_final.png`` (replay of imported study sessions): final task weights of the
  replayed learner against the study robot's, a point per session, a panel per task.

Files are written atomically; PNG metadata carries no software version or date, so the same
evaluation gives byte-identical images.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from phri_data.store.atomic import atomic_path

Array = NDArray[np.float64]

PLOT_METRICS: Final = {
    "closed-loop": ("effort_l2_Nm", "interaction_time_s", "regret"),
    "replay": ("effort_l2_Nm", "interaction_time_s", "final_regret"),
}
LABELS: Final = {
    "effort_l2_Nm": "effort Σ‖τ_H‖ (N·m)",
    "interaction_time_s": "interaction time (s)",
    "regret": "regret θ*ᵀΦ(ξ_exec) − θ*ᵀΦ(ξ*)",
    "final_regret": "final regret θ*ᵀΦ(ξ(θ̂)) − θ*ᵀΦ(ξ*)",
    "episode_return": "return −θ*ᵀΦ(ξ_exec)",
    "final_distance": "final distance to goal (of start)",
}
COLORS: Final = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf")


def metric_plot(
    path: Path, metric: str, rows: Sequence[Mapping[str, Any]], learners: Sequence[str]
) -> bool:
    """Box + strip plot of `metric` per task (panels) and learner; False if no values."""
    tasks = sorted({str(r["task"]) for r in rows if r.get(metric) is not None})
    if not tasks:
        return False
    fig = Figure(figsize=(3.2 * len(tasks) + 0.8, 3.6), dpi=100, layout="constrained")
    axes = fig.subplots(1, len(tasks), squeeze=False)[0]
    for ax, task in zip(axes, tasks, strict=True):
        data = [
            np.array(
                [
                    float(r[metric])
                    for r in rows
                    if r["task"] == task and r["learner"] == name and r.get(metric) is not None
                ],
                dtype=np.float64,
            )
            for name in learners
        ]
        present = [i for i, d in enumerate(data) if d.size]
        if present:
            ax.boxplot(
                [data[i] for i in present],
                positions=[float(i) for i in present],
                widths=0.5,
                showfliers=False,
            )
        for i in present:
            spread = np.linspace(-0.12, 0.12, data[i].size) if data[i].size > 1 else np.zeros(1)
            ax.plot(i + spread, data[i], "o", ms=4, alpha=0.7, color=COLORS[i % len(COLORS)])
        ax.set_xticks(range(len(learners)), list(learners))
        ax.set_xlim(-0.6, len(learners) - 0.4)
        ax.set_title(task)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel(LABELS.get(metric, metric))
    save_figure(fig, path)
    return True


def theta_plot(
    path: Path,
    task: str,
    feature_names: Sequence[str],
    theta_star: Array,
    runs: Mapping[str, Sequence[tuple[Array, Array]]],
) -> bool:
    """θ̂(t) of every learner (`runs`: learner -> [(t_s (K,), θ̂ (K, F))]) against θ* (F,)."""
    if not any(runs.values()):
        return False
    n_feat = len(feature_names)
    fig = Figure(figsize=(4.2 * n_feat, 3.4), dpi=100, layout="constrained")
    axes = fig.subplots(1, n_feat, squeeze=False)[0]
    for j, ax in enumerate(axes):
        for i, (name, sessions) in enumerate(sorted(runs.items())):
            color = COLORS[i % len(COLORS)]
            for t_s, theta in sessions:
                ax.step(t_s, theta[:, j], where="post", color=color, lw=0.6, alpha=0.3)
            if sessions and all(len(t) == len(sessions[0][0]) for t, _ in sessions):
                mean = np.mean([theta[:, j] for _, theta in sessions], axis=0)
                ax.step(sessions[0][0], mean, where="post", color=color, lw=2.0, label=name)
        ax.axhline(float(theta_star[j]), color="k", ls="--", lw=1.2, label="θ*")
        ax.set_title(f"{task}: θ̂[{feature_names[j]}]")
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("weight (cost form)")
    axes[-1].legend(loc="best", fontsize=8)
    save_figure(fig, path)
    return True


def study_final_plot(path: Path, rows: Sequence[Mapping[str, Any]]) -> bool:
    """Final learned task weight, replay against the study robot, one point per session (rows of
    `phri_data.evaluators.study_agreement`), one panel per task, y = x dashed; False if none."""
    tasks = sorted({str(r["task"]) for r in rows})
    if not tasks:
        return False
    fig = Figure(figsize=(3.4 * len(tasks) + 0.6, 3.4), dpi=100, layout="constrained")
    axes = fig.subplots(1, len(tasks), squeeze=False)[0]
    for ax, task in zip(axes, tasks, strict=True):
        mine = [r for r in rows if r["task"] == task]
        study = np.array([r["study_final"][1:] for r in mine], dtype=np.float64)
        replay = np.array([r["learner_final"][1:] for r in mine], dtype=np.float64)
        for j in range(study.shape[1]):
            ok = np.array([bool(r["within_target"]) for r in mine])
            color = COLORS[j % len(COLORS)]
            ax.plot(study[ok, j], replay[ok, j], "o", ms=4, color=color, alpha=0.8)
            ax.plot(study[~ok, j], replay[~ok, j], "x", ms=6, color=color)
        hi = max(float(np.max(study, initial=0.0)), float(np.max(replay, initial=0.0)), 1e-3)
        lo = min(float(np.min(study, initial=0.0)), float(np.min(replay, initial=0.0)), 0.0)
        ax.plot([lo, hi], [lo, hi], "k--", lw=1.0)
        ax.set_title(f"{task} ({len(mine)} sessions; x: off target)")
        ax.set_xlabel("study robot's final weight")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("replayed final weight")
    save_figure(fig, path)
    return True


def save_figure(fig: Figure, path: Path) -> None:
    """Write `fig` as a PNG atomically, without version or date metadata."""
    with atomic_path(path, make_parents=True) as tmp:
        fig.savefig(tmp, format="png", metadata={"Software": None})
