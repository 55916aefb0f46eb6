"""Published reference values the reports print next to simulated results.

Bajcsy, Losey, O'Malley, Dragan. "Learning Robot Objectives from Physical Human Interaction",
CoRL 2017 (PMLR 78): objective results of the user study, ratios of means of the impedance-only
condition (A, learner ``none``) over online learning (B, learner ``map``) per task.
"""

from __future__ import annotations

from typing import Final

STUDY_CITATION: Final = "Bajcsy et al., CoRL 2017"

STUDY_RATIOS: Final = {
    "cup": {"effort_l2_Nm": 2.7, "interaction_time_s": 2.3},
    "table": {"effort_l2_Nm": 3.0, "interaction_time_s": 2.2},
    "laptop": {"effort_l2_Nm": 4.8, "interaction_time_s": 4.5},
}
"""task -> metric -> mean(none) / mean(map) reported by the study."""

STUDY_MEANS: Final = {
    "cup": {
        "none": {"effort_l2_Nm": 168.8, "interaction_time_s": 5.37},
        "map": {"effort_l2_Nm": 63.6, "interaction_time_s": 2.34},
    },
    "table": {
        "none": {"effort_l2_Nm": 363.5, "interaction_time_s": 4.92},
        "map": {"effort_l2_Nm": 117.0, "interaction_time_s": 2.25},
    },
    "laptop": {
        "none": {"effort_l2_Nm": 401.0, "interaction_time_s": 7.71},
        "map": {"effort_l2_Nm": 86.9, "interaction_time_s": 1.71},
    },
}
"""task -> learner (A = none, B = map) -> metric -> mean over the 20 sessions of the CoRL 2017
logs (10 participants × 2 attempts; `phri import iact-corl2017`, effort Σ‖τ‖ over the logged
interaction samples, interaction time = samples × 0.1 s), to one decimal of the import's value;
tests check them against the import of the logs."""
