"""Arrow schema of ``tables/sessions.parquet``: one row per session (docs/format.md).

Metric columns carry the fixed names of docs/metrics.md (`phri_data.metrics`):
the logged session's own values, computed by the recorder (or importer) from what happened.
Human-model parameters are one JSON column (``human_params_json``) because models differ;
DuckDB reads it with ``json_extract``. ``config_json`` is the resolved `SessionConfig` (the
MCAP's config attachment): with it, a session can be re-simulated exactly (closed-loop
evaluation swaps only the learner).

Participants (*added in 1.3.0*): ``participant`` names the person, so the sessions of one
person group together whatever the learner. Imports: ``<study>-p<PP>`` from the study's file
names (``corl2017-p03``), ``study`` (``corl2017``, ``hri2018``), ``condition`` (the study's
method letter, ``A``/``B``; ``optimal`` for a reference demonstration) and ``attempt`` (1, 2).
Simulation: the sampled participant (`phri_data.recorders.config.simulated_participant`),
``study`` null, ``condition`` the learner, ``attempt`` null. Datasets of format 1.2.0 and
older lack these four columns; readers treat them as null.

Campaigns (*added in 1.5.0*): the episodes of one campaign (``phri record --episodes K``, the
same participant and one learner whose learnt state carries over from episode to episode) share
``campaign_id`` and are numbered by ``episode`` (0, 1, …, K − 1); both are null for a lone
session and in older datasets.
"""

from __future__ import annotations

from typing import Final

import pyarrow as pa

_F64_LIST = pa.list_(pa.float64())

SESSIONS_SCHEMA: Final = pa.schema(
    [
        ("session_id", pa.string()),
        ("index", pa.int64()),
        ("seed", pa.int64()),
        ("task", pa.string()),
        ("learner", pa.string()),
        ("human", pa.string()),
        ("participant", pa.string()),
        ("study", pa.string()),
        ("condition", pa.string()),
        ("attempt", pa.int64()),
        ("campaign_id", pa.string()),
        ("episode", pa.int64()),
        ("human_params_json", pa.string()),
        ("config_json", pa.string()),
        ("feature_names", pa.list_(pa.string())),
        ("theta0", _F64_LIST),
        ("theta_star", _F64_LIST),
        ("theta_final", _F64_LIST),
        ("duration_s", pa.float64()),
        ("n_steps", pa.int64()),
        ("source", pa.string()),
        ("effort_l2_Nm", pa.float64()),
        ("effort_abs_Nm", pa.float64()),
        ("effort_force_Ns", pa.float64()),
        ("interaction_time_s", pa.float64()),
        ("n_corrections", pa.int64()),
        ("task_cost", pa.float64()),
        ("efficiency_cost", pa.float64()),
        ("regret", pa.float64()),
        ("final_regret", pa.float64()),
        ("theta_angle_rad", pa.float64()),
        ("theta_l2", pa.float64()),
        ("weight_path", pa.float64()),
        ("undo_count", pa.int64()),
        ("episode_return", pa.float64()),
        ("final_distance", pa.float64()),
    ]
)
