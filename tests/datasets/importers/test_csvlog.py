"""The shared study-log parsing (no study data needed): layouts, quirks and error locations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from phri_data.importers import iact_corl2017, iact_hri2018
from phri_data.importers.base import theta_history
from phri_data.importers.csvlog import (
    SessionKey,
    StudyLogError,
    check_increasing,
    parse_session_name,
    read_matrix,
    read_row_major,
)

ROWS = ("time", "j1")


def _write(tmp_path: Path, text: str, name: str = "f.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_row_major_with_header(tmp_path: Path) -> None:
    path = _write(tmp_path, "total_trajT: 16.5\ntime,0.0,0.1,0.2\nj1,1.0,2.0,3.0\n")
    table = read_row_major(path, ROWS, header_keys=("total_trajT",))
    assert table.header == {"total_trajT": 16.5}
    np.testing.assert_array_equal(table.rows["j1"], [1.0, 2.0, 3.0])
    assert table.lines == {"time": 2, "j1": 3} and table.n_samples == 3
    np.testing.assert_array_equal(table.stack(ROWS), [[0.0, 1.0], [0.1, 2.0], [0.2, 3.0]])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "file is empty"),
        ("time,0.0,0.1\n", r"1 data lines after the header, expected 2"),
        ("time,0.0,0.1\nj2,1.0,2.0\n", r"f.csv:2: row name 'j2', expected 'j1'"),
        ("time,0.0,0.1\nj1,1.0\n", r"f.csv:2: row 'j1' has 1 values, the rows above have 2"),
        ("time,0.0,0.1\nj1,1.0,x2\n", r"f.csv:2: column 2: 'x2' is not a number"),
        ("time,0.0,inf\nj1,1.0,2.0\n", r"f.csv:1: column 2: 'inf' is not finite"),
        ("time\nj1\n", r"f.csv:1: rows hold no samples"),
    ],
)
def test_row_major_errors_name_file_and_line(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(StudyLogError, match=message):
        read_row_major(_write(tmp_path, text), ROWS)


def test_header_line_is_required(tmp_path: Path) -> None:
    with pytest.raises(StudyLogError, match=r"f.csv:1: expected a header line 'total_trajT"):
        read_row_major(_write(tmp_path, "time,0.0\nj1,1.0\n"), ROWS, header_keys=("total_trajT",))


def test_cut_last_row_only_where_allowed(tmp_path: Path) -> None:
    """CoRL 2017 weights files that end inside their last row (no final newline)."""
    path = _write(tmp_path, "time,0.000011,3.5,4.0,5.0\nweights,0.000000,0.500000,0.7")
    table = read_row_major(path, ("time", "weights"), allow_cut_last_row=True)
    np.testing.assert_array_equal(table.rows["weights"], [0.0, 0.5])  # "0.7" was cut: dropped
    assert table.cut_values == 2
    with pytest.raises(StudyLogError, match="has 3 values"):
        read_row_major(path, ("time", "weights"))
    ended = _write(tmp_path, "time,0.0,3.5\nweights,0.000000\n", "g.csv")
    with pytest.raises(StudyLogError, match="truncated"):  # a final newline: not the quirk
        read_row_major(ended, ("time", "weights"), allow_cut_last_row=True)


def test_matrix(tmp_path: Path) -> None:
    m = read_matrix(_write(tmp_path, "0.0,1.0,2.0\n0.1,1.5,2.5\n"), 3)
    np.testing.assert_array_equal(m.values, [[0.0, 1.0, 2.0], [0.1, 1.5, 2.5]])
    np.testing.assert_array_equal(m.lines, [1, 2])
    with pytest.raises(StudyLogError, match=r"f.csv:2: 2 values, expected 3"):
        read_matrix(_write(tmp_path, "0.0,1.0,2.0\n0.1,1.5\n"), 3)
    with pytest.raises(StudyLogError, match="file is missing"):
        read_matrix(tmp_path / "absent.csv", 3)


def test_times_must_increase(tmp_path: Path) -> None:
    path = tmp_path / "f.csv"
    check_increasing(path, "time", np.array([0.0, 0.1, 0.2]))
    with pytest.raises(StudyLogError, match=r"from sample 2 \(t=0.100000 s\) to sample 3"):
        check_increasing(path, "time", np.array([0.0, 0.1, 0.1004]))
    check_increasing(path, "time", np.array([0.0, 0.1, 0.1004]), min_step_ms=0)
    with pytest.raises(StudyLogError, match="negative"):
        check_increasing(path, "time", np.array([-0.1, 0.1]))


def test_file_names_of_both_studies() -> None:
    corl, hri = iact_corl2017.PATTERN, iact_hri2018.PATTERN
    assert parse_session_name(Path("force/force33B2.csv"), "force", corl) == SessionKey(
        3, 3, "B", 2
    )
    # HRI 2018: the participant is every digit before the task digit
    assert parse_session_name(Path("force101B2.csv"), "force", hri) == SessionKey(10, 1, "B", 2)
    assert parse_session_name(Path("force01A1.csv"), "force", hri) == SessionKey(0, 1, "A", 1)
    for bad in ("force123B1.csv", "forceX1B1.csv", "force11C1.csv", "weights11B1.csv"):
        with pytest.raises(StudyLogError, match="does not parse"):
            parse_session_name(Path(bad), "force", corl)
    assert iact_corl2017.session_id(SessionKey(3, 3, "B", 2)) == "corl2017-p03-laptop-B2"
    assert iact_hri2018.session_id(SessionKey(10, 2, "A", 1)) == "hri2018-p10-cup-table-A1"


def test_theta_history_prepends_theta0_and_the_efficiency_weight() -> None:
    t, th = theta_history(np.array([3.4, 4.0]), np.array([[0.1, 0.2], [0.3, 1.0]]), (1.0, 0, 0))
    np.testing.assert_array_equal(t, [0.0, 3.4, 4.0])
    np.testing.assert_array_equal(th, [[1, 0, 0], [1, 0.1, 0.2], [1, 0.3, 1.0]])
    t, th = theta_history(np.array([1e-5, 2.0]), np.array([0.0, 0.5]), (1.0, 0.0))
    np.testing.assert_array_equal(t, [1e-5, 2.0])  # CoRL logs θ0 itself at t ≈ 0
    np.testing.assert_array_equal(th, [[1, 0.0], [1, 0.5]])


def test_logged_samples_one_observation_per_row() -> None:
    from phri_data.errors import LearnerError
    from phri_data.learners.observations import logged_samples
    from phri_data.schema.records import StepBlock

    n = 4
    tau = np.zeros((n, 7))
    tau[1, 4] = 1.5  # below INTERACTION_THRESHOLD_NM on joint 5: still the study's sample
    tau[3, 0] = -9.0
    steps = StepBlock(
        t_ns=np.array([1, 100, 180, 300], dtype=np.int64) * 1_000_000,
        q_rad=np.arange(n * 7, dtype=np.float64).reshape(n, 7),
        qd_rad_s=np.zeros((n, 7)),
        tau_cmd_Nm=np.zeros((n, 7)),
        ee_pos_world_m=np.zeros((n, 3)),
        ee_quat_world_xyzw=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
        wrench_ee_N=np.zeros((n, 6)),
        tau_human_Nm=tau,
    )
    obs = logged_samples(steps)
    assert [o.t_s for o in obs] == [0.001, 0.1, 0.18, 0.3]
    assert [o.interacting for o in obs] == [False, True, False, True]
    np.testing.assert_array_equal(obs[3].tau_human_Nm, tau[3])
    np.testing.assert_array_equal(obs[2].q_rad, steps.q_rad[2])
    back = StepBlock(**{**steps.__dict__, "t_ns": steps.t_ns[::-1].copy()})
    with pytest.raises(LearnerError, match="increasing time order"):
        logged_samples(back)
