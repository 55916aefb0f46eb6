"""The 16 CoRL 2017 ``weights/`` files whose last row stops early are not truncated: each stops at
the first update past the end of the study plan (t ≥ 13 s: int(t/0.5) + 1 + 5 > 31), where the
study's update returned None and ``save_weights`` raised on ``'%f' % None``."""

from __future__ import annotations

from pathlib import Path

from phri_data.importers.csvlog import COMPLETE_NUMBER, read_row_major
from phri_data.importers.iact_corl2017 import WEIGHT_ROWS


def test_short_weights_rows_stop_where_the_study_update_returned_none(
    shared_datasets: Path,
) -> None:
    short = []
    for path in sorted((shared_datasets / "iact_corl2017" / "weights").glob("*.csv")):
        if path.read_bytes().endswith(b"\n"):
            continue
        table = read_row_major(path, WEIGHT_ROWS, allow_cut_last_row=True)
        t, w = table.rows["time"], table.rows["weights"]
        assert table.cut_values == t.size - w.size > 0, path.name
        last = path.read_text().rstrip().rsplit(",", 1)[-1]
        assert COMPLETE_NUMBER.fullmatch(last), path.name  # no number was cut
        assert int(t[w.size] / 0.5) + 1 + 5 > 31, (path.name, t[w.size])  # end-of-plan rule
        short.append(path.name)
    assert len(short) == 16
