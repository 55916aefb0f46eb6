"""What a finished calibration writes into its folder.

* ``human_params.json`` — the fitted parameters as a human-parameter file
  (`phri_data.humans.params_file`; ``phri record --human-params FILE``), with how they were
  obtained under ``calibration``: the sessions fitted, profile, arm, participants, seed,
  optimiser, evaluations, loss, every task × metric distance and the package versions.
* ``report.md`` — real vs simulated per task and metric (means, ratio, KS), the fitted values,
  and the realism checks of the simulated sessions (time at the force limit, path length).
* ``behaviour.parquet`` — one row per real and per simulated session: its behaviour metrics.
* ``plots/calibration.png`` — per task (rows) and main metric (columns), the distributions over
  sessions (empirical CDFs) of the real and the simulated sessions.

Every file is written atomically and holds no time or host name: the same request on the same
locked versions gives the same bytes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from phri_data.calibration.behaviour import BEHAVIOUR_METRICS, METRIC_NAMES
from phri_data.calibration.fit import CalibrationResult
from phri_data.calibration.loss import FORCE_LIMIT_SHARE_MAX, PATH_RATIO_MAX
from phri_data.calibration.twins import Twin
from phri_data.calibration.validate import Validation, validation_lines
from phri_data.humans.params_file import HumanParamsFile
from phri_data.store.atomic import atomic_path, atomic_write_bytes

PARAMS_NAME: Final = "human_params.json"
REPORT_NAME: Final = "report.md"
BEHAVIOUR_NAME: Final = "behaviour.parquet"
PLOT_NAME: Final = "plots/calibration.png"
PLOT_METRICS: Final = (
    "effort_l2_Nm",
    "interaction_time_s",
    "n_corrections",
    "correction_s",
    "path_ratio",
)


def write_outputs(result: CalibrationResult, out: Path) -> list[Path]:
    """Write every file of the module docstring into `out`; returns their paths."""
    from phri_data.provenance import current_provenance

    spec = result.spec
    calibration = {
        "fitted_on": {
            "condition": spec["condition"],
            "tasks": spec["tasks"],
            "sessions": spec["real_sessions"],
            "session_ids": [s.session_id for s in result.real],
        },
        "profile": spec["profile"],
        "arm": spec["arm"],
        "participants_per_task": spec["participants"],
        "seed": spec["seed"],
        "optimiser": f"CMA-ES (cma), popsize {spec['popsize']}, sigma0 {spec['sigma0']}, "
        "unit-cube coordinates",
        "fit": [f[0] for f in spec["fit"]],
        "evaluations": result.evaluations,
        "loss": _round(result.loss),
        "distances": {
            d.task + "/" + d.metric: {
                "real": _round(d.mean_real),
                "sim": _round(d.mean_sim),
                "ratio": _round(d.ratio),
                "ks": _round(d.ks),
            }
            for d in result.distances
        },
        "versions": current_provenance(),
    }
    if result.validation is not None:
        calibration["validation"] = result.validation.to_dict()
    doc = HumanParamsFile(model=spec["human"], params=result.values, calibration=calibration)
    paths = [
        atomic_write_bytes(out / PARAMS_NAME, doc.to_json()),
        atomic_write_bytes(out / REPORT_NAME, report_text(result).encode()),
        _write_behaviour(result, out / BEHAVIOUR_NAME),
    ]
    plot = _plot(result, out / PLOT_NAME)
    if plot is not None:
        paths.append(plot)
    return paths


def write_check(validation: Validation, source: str, dataset: Path, out: Path) -> Path:
    """``out/report.md`` of a check without fit (`phri_data.calibration.fit.check_human`)."""
    lines = [
        f"# Check of {source} on {dataset}",
        "",
        "Every condition of the dataset under its own learner, the same simulated participants "
        f"in each (paired), profile {validation.profile}, {validation.participants} per task, "
        f"seed {validation.seed}. Nothing here was fitted: every condition is held out.",
        "",
        *validation_lines(validation),
        "",
    ]
    return atomic_write_bytes(out / REPORT_NAME, "\n".join(lines).encode())


def write_twins_report(twins: Sequence[Twin], out: Path) -> Path:
    """``out/report.md`` of a per-participant fit: each twin's loss and, per task, the real and
    simulated mean effort and interaction time of its participant."""
    lines = [
        "# Twins: one fitted human per participant",
        "",
        "| participant | task | metric | real mean | twin mean | ratio | KS | loss |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for twin in twins:
        for d in twin.distances:
            if d.metric in ("effort_l2_Nm", "interaction_time_s"):
                lines.append(
                    f"| {twin.participant} | {d.task} | {d.metric} | {_fmt(d.mean_real)} | "
                    f"{_fmt(d.mean_sim)} | {d.ratio:.2f} | {d.ks:.2f} | {twin.loss:.3g} |"
                )
    return atomic_write_bytes(out / REPORT_NAME, ("\n".join(lines) + "\n").encode())


def realism(result: CalibrationResult) -> dict[str, float]:
    """The largest share of contact time at the force limit and the largest path ratio over
    the simulated sessions of the best candidate."""
    return {
        "at_force_limit_fraction": max(
            (float(r["at_force_limit_fraction"]) for r in result.simulated), default=0.0
        ),
        "path_ratio": max((float(r["path_ratio"]) for r in result.simulated), default=0.0),
    }


def report_text(result: CalibrationResult) -> str:
    """Markdown report (module docstring)."""
    spec = result.spec
    lines = [
        f"# Calibration of the {spec['human']!r} human",
        "",
        f"Fitted on {spec['real_sessions']} real sessions of condition {spec['condition']} "
        f"({', '.join(spec['tasks'])}); {spec['participants']} simulated participants per task "
        f"(seed {spec['seed']}, learner none, profile {spec['profile']}, arm "
        f"{', '.join(sorted(set(spec['arm'].values())))}); {result.evaluations} evaluations, "
        f"CMA-ES popsize {spec['popsize']}. "
        f"Loss {result.loss:.4g} (mean over tasks of Σ w (ln ratio² + KS)).",
        "",
        "## Fitted parameters",
        "",
        "| parameter | value |",
        "|---|---|",
        *(f"| {k} | {v:.4g} |" for k, v in result.values.items()),
        "",
        "## Real vs simulated, per task",
        "",
        "ratio = (mean sim + δ)/(mean real + δ); KS = two-sample Kolmogorov–Smirnov statistic "
        "over sessions.",
        "",
        "| task | metric | real mean | sim mean | ratio | KS |",
        "|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {d.task} | {d.metric} | {_fmt(d.mean_real)} | {_fmt(d.mean_sim)} | "
        f"{d.ratio:.2f} | {d.ks:.2f} |"
        for d in result.distances
    ]
    checks = realism(result)
    lines += [
        "",
        "## Realism of the simulated sessions",
        "",
        f"- largest share of contact time at the force limit: "
        f"{checks['at_force_limit_fraction']:.2f} (check: ≤ {FORCE_LIMIT_SHARE_MAX})",
        f"- largest executed / planned EE path length: {checks['path_ratio']:.2f} "
        f"(check: ≤ {PATH_RATIO_MAX})",
        "",
        f"![distributions]({PLOT_NAME})",
        "",
    ]
    if result.validation is not None:
        lines += [
            "## Every condition, simulated with the fitted human",
            "",
            "Each condition under its own learner, the same simulated participants in each "
            f"(paired), profile {result.validation.profile}; the study's condition "
            f"{spec['condition']} was fitted, the others are held out.",
            "",
            *validation_lines(result.validation),
            "",
        ]
    return "\n".join(lines)


def _write_behaviour(result: CalibrationResult, path: Path) -> Path:
    rows: list[dict[str, Any]] = [
        {"source": "real", "task": s.task, "session": s.session_id, **s.metrics}
        for s in result.real
    ]
    rows += [
        {
            "source": "simulated",
            "task": str(r["task"]),
            "session": f"participant-{int(r['participant_index']):04d}",
            **{m: float(r[m]) for m in METRIC_NAMES},
        }
        for r in result.simulated
    ]
    schema = pa.schema(
        [("source", pa.string()), ("task", pa.string()), ("session", pa.string())]
        + [(m, pa.float64()) for m in METRIC_NAMES]
    )
    table = pa.Table.from_pylist(rows, schema=schema)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return path


def _plot(result: CalibrationResult, path: Path) -> Path | None:
    from matplotlib.figure import Figure

    tasks = list(result.spec["tasks"])
    if not tasks:
        return None
    units = {m.name: m.description for m in BEHAVIOUR_METRICS}
    fig = Figure(figsize=(3.0 * len(PLOT_METRICS), 2.4 * len(tasks)), dpi=90, layout="constrained")
    axes = fig.subplots(len(tasks), len(PLOT_METRICS), squeeze=False)
    for i, task in enumerate(tasks):
        real = [s.metrics for s in result.real if s.task == task]
        sim = [r for r in result.simulated if r["task"] == task]
        for j, metric in enumerate(PLOT_METRICS):
            ax = axes[i][j]
            for rows, label, color in ((real, "real", "#1f77b4"), (sim, "simulated", "#d62728")):
                v = np.sort([float(r[metric]) for r in rows if math.isfinite(float(r[metric]))])
                if v.size:
                    ax.step(
                        v, np.arange(1, v.size + 1) / v.size, where="post", label=label, color=color
                    )
            ax.set_ylim(0, 1.02)
            if i == 0:
                ax.set_title(metric, fontsize=9)
            if j == 0:
                ax.set_ylabel(f"{task}\nfraction of sessions", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.set_xlabel(units[metric], fontsize=7)
    axes[0][0].legend(fontsize=7)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", metadata={"Software": None})
    return path


def _round(value: float) -> float | None:
    return None if not math.isfinite(value) else float(f"{value:.6g}")


def _fmt(value: float) -> str:
    return "—" if not math.isfinite(value) else f"{value:.4g}"
