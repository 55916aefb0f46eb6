"""θ̂(t) of every learner an evaluation replayed on one session (its ``thetas.parquet``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from phri_data.errors import ViewerError
from phri_data.evaluators.outputs import THETAS_FILE
from phri_data.viz.streams import F64, I64


def evaluation_thetas(evaluation_dir: Path, session_id: str) -> dict[str, tuple[I64, F64]]:
    """``{learner: (t_ns (K,), θ̂ (K, F))}`` for ``session_id``, learners in file order.

    t_s of the evaluation (s since the session start) becomes ns of session time, the
    viewer's duration timeline (`phri_data.viz.timeline.TIMELINE`) that the arm also uses.
    Learners without a weight estimate (null θ̂) are left out. Raises ViewerError when the
    folder is not an evaluation or did not evaluate this session.
    """
    path = evaluation_dir / THETAS_FILE
    if not path.is_file():
        raise ViewerError(
            f"{evaluation_dir}: not an evaluation folder (no {THETAS_FILE}; "
            "make one with `phri evaluate DATASET --out DIR`)"
        )
    try:
        table = pq.read_table(path, columns=["session_id", "learner", "t_s", "theta"])
    except (pa.ArrowException, OSError) as err:
        raise ViewerError(f"{path}: cannot read the evaluation's θ̂ table: {err}") from err
    rows = table.filter(pc.equal(table["session_id"], session_id))
    if not rows.num_rows:
        raise ViewerError(f"{path}: no θ̂ rows for session_id {session_id!r}")
    learners = rows["learner"].to_pylist()
    t_s = rows["t_s"].to_numpy(zero_copy_only=False)
    thetas = rows["theta"].to_pylist()
    out: dict[str, tuple[I64, F64]] = {}
    for name in dict.fromkeys(learners):
        keep = [i for i, n in enumerate(learners) if n == name and thetas[i] is not None]
        if not keep:
            continue
        theta = np.asarray([thetas[i] for i in keep], dtype=np.float64)
        t_ns = np.round(t_s[keep] * 1e9).astype(np.int64)
        out[name] = (t_ns, theta)
    return out
