"""How a person behaved in one session: the per-session summaries a calibration compares.

One definition for a real session (an imported study log) and a simulated one, computed from
what both have: the 10 Hz interaction samples (cleaned torques, as the study robot logged them),
the corrections (contiguous runs of interaction samples), the executed end-effector path at
10 Hz and the EE path of the robot's first plan. `BEHAVIOUR_METRICS` lists them with the
resolution δ that keeps a ratio of means finite and the weight each has in the loss
(`phri_data.calibration.loss`).

Metrics whose value is undefined for a session (the onset times of a session without a
correction) are NaN and left out of that metric's mean and distribution.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

PATH_RATE_HZ: Final = 10.0
"""Rate of the executed EE path compared (the studies' ~10 Hz joint log): a path length depends
on the sampling rate, so the 1 kHz simulated path is taken at the same rate."""


@dataclass(frozen=True)
class BehaviourMetric:
    """One per-session summary: name (its unit in the name), resolution δ (in its unit: added to
    both means of a ratio) and weight in the loss."""

    name: str
    delta: float
    weight: float
    description: str


BEHAVIOUR_METRICS: Final = (
    BehaviourMetric("effort_l2_Nm", 1.0, 2.0, "Σ over interaction samples of ‖τ_H‖₂ (N·m)"),
    BehaviourMetric("interaction_time_s", 0.1, 2.0, "interaction samples × 0.1 s"),
    BehaviourMetric("n_corrections", 0.5, 1.0, "contiguous runs of interaction samples"),
    BehaviourMetric("correction_s", 0.1, 1.0, "mean duration of a correction (s)"),
    BehaviourMetric(
        "torque_peak_to_mean", 0.05, 0.5, "largest / mean ‖τ_H‖ over interaction samples"
    ),
    BehaviourMetric("first_onset_s", 0.1, 0.25, "start of the first correction (s)"),
    BehaviourMetric("mean_onset_s", 0.1, 0.25, "mean start time of the corrections (s)"),
    *(
        BehaviourMetric(f"peak_tau_j{j}_Nm", 0.5, 0.1, f"largest |τ_H| on joint {j} (N·m)")
        for j in range(1, 8)
    ),
    BehaviourMetric("path_ratio", 0.01, 1.0, "executed / planned EE path length at 10 Hz"),
    BehaviourMetric(
        "max_deviation_m", 0.005, 0.25, "largest distance of the executed EE from the plan (m)"
    ),
)
"""Resolutions: one interaction sample (0.1 s, 1 N·m at the 1 N·m wrist threshold), half a
correction, half the smallest logged torque step; 1 % of a path; 5 mm. Weights: effort and
interaction time, the studies' outcomes, count twice; the number and length of corrections and
the path length once; the
shape of a push (peak over mean torque: 1.5–2.1 in the CoRL 2017 condition-A medians, near 1
for a push held at a force limit) half; when corrections happen and each joint's peak torque
less (seven joints together weigh 0.7)."""

METRIC_NAMES: Final = tuple(m.name for m in BEHAVIOUR_METRICS)


def behaviour(
    *,
    effort_l2_Nm: float,
    interaction_time_s: float,
    corrections_s: Sequence[tuple[float, float]],
    interaction_tau_Nm: Array,
    ee_executed_world_m: Array,
    ee_planned_world_m: Array,
) -> dict[str, float]:
    """The `BEHAVIOUR_METRICS` of one session.

    corrections_s: (start, end) times in s of every correction; interaction_tau_Nm (M, 7) the
    cleaned torques of the interaction samples; ee_executed_world_m (K, 3) the executed EE path
    at ~`PATH_RATE_HZ`, in time order; ee_planned_world_m (W, 3) the EE positions of the first
    plan's waypoints (world frame, m).
    """
    starts = np.array([c[0] for c in corrections_s], dtype=np.float64)
    durations = np.array([c[1] - c[0] for c in corrections_s], dtype=np.float64)
    tau = np.abs(np.asarray(interaction_tau_Nm, dtype=np.float64).reshape(-1, 7))
    peaks = tau.max(axis=0) if tau.size else np.zeros(7)
    norms = np.linalg.norm(tau, axis=1)
    executed = np.asarray(ee_executed_world_m, dtype=np.float64).reshape(-1, 3)
    planned = np.asarray(ee_planned_world_m, dtype=np.float64).reshape(-1, 3)
    out = {
        "effort_l2_Nm": float(effort_l2_Nm),
        "interaction_time_s": float(interaction_time_s),
        "n_corrections": float(starts.size),
        "correction_s": float(durations.mean()) if durations.size else 0.0,
        "first_onset_s": float(starts.min()) if starts.size else float("nan"),
        "mean_onset_s": float(starts.mean()) if starts.size else float("nan"),
        "torque_peak_to_mean": (
            float(norms.max() / norms.mean()) if norms.size and norms.mean() > 0 else float("nan")
        ),
        **{f"peak_tau_j{j + 1}_Nm": float(peaks[j]) for j in range(7)},
        "path_ratio": path_length(executed) / max(path_length(planned), 1e-9),
        "max_deviation_m": max_distance_to_path(executed, planned),
    }
    return out


def path_length(points: Array) -> float:
    """Length (m) of the polyline through points (K, 3)."""
    if len(points) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def max_distance_to_path(points: Array, path: Array) -> float:
    """Largest distance (m) from any of points (K, 3) to the polyline path (W, 3)."""
    if len(points) == 0 or len(path) == 0:
        return 0.0
    if len(path) == 1:
        return float(np.linalg.norm(points - path[0], axis=1).max())
    a, b = path[:-1], path[1:]  # segments (S, 3)
    ab = b - a
    t = np.einsum("ksd,sd->ks", points[:, None, :] - a[None], ab) / np.maximum(
        np.einsum("sd,sd->s", ab, ab), 1e-18
    )
    closest = a[None] + np.clip(t, 0.0, 1.0)[:, :, None] * ab[None]
    dist = np.linalg.norm(points[:, None, :] - closest, axis=2).min(axis=1)
    return float(dist.max())
